"""The Makefile installs only when a source changed; pyproject.toml is in the form setuptools reads without
warnings."""

import os
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _dry_run(venv: Path, target: str) -> list[str]:
    proc = subprocess.run(["make", "-n", "--no-print-directory", target, f"VENV={venv}"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60, check=True)
    return proc.stdout.splitlines()


@pytest.mark.skipif(shutil.which("make") is None, reason="no make on this machine")
@pytest.mark.parametrize("target", ["test", "run"])
def test_make_installs_only_when_a_source_is_newer_than_the_last_install(tmp_path, target):
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").write_text("")
    stamp = venv / ".installed"
    stamp.write_text("")
    sources = [ROOT / "pyproject.toml", ROOT / "README.md"] + [
        p for d in ("sensor_agent", "robot_navigator", "world_sim", "msgs_json", "resource")
        for p in (ROOT / d).rglob("*") if p.is_file()]
    newest = max(p.stat().st_mtime for p in sources)
    os.utime(stamp, (newest + 10, newest + 10))
    assert not any("pip install" in line for line in _dry_run(venv, target))
    os.utime(stamp, (0, 0))  # older than every source
    assert any("pip install" in line for line in _dry_run(venv, target))


def test_the_license_is_an_spdx_expression():
    # A table ({text = ...}) makes setuptools >= 77 print a deprecation warning at every install.
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["license"] == "Apache-2.0"
    assert any(r.startswith("setuptools>=77") for r in meta["build-system"]["requires"])
