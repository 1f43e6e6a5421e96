"""The swarmnav command line: outputs, and one-line errors with exit status 2."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from world_sim.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_run_writes_results_trace_and_figure(tmp_path, capsys):
    out, trace, fig = tmp_path / "r.json", tmp_path / "t.jsonl", tmp_path / "m.png"
    code = main(["run", "--quiet", "--seed", "1", "--set", "max_epochs=300", "--out", str(out), "--trace",
                 str(trace), "--figure", str(fig)])
    assert code == 0
    r = json.loads(out.read_text())
    for key in ("success", "reason", "epochs", "first_aware_epoch", "waypoints", "waypoint_beliefs",
                "distance_to_target", "trajectory", "controls", "path_length", "straight_line", "messages",
                "wall_s", "scenario"):
        assert key in r
    assert r["scenario"]["d_bar"] >= 1 and r["scenario"]["seed"] == 1
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(trace.read_text().splitlines()) == r["epochs"] + 1
    assert "success=" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["run", "--set", "theta=2"], r"swarmnav: error: theta: must be in (0, 1), got 2.0"),
    (["run", "--set", "kernal=imq"], "swarmnav: error: kernal: unknown scenario key"),
    (["run", "--set", "theta"], "swarmnav: error: --set 'theta': expected key=value"),
    (["run", "--scenario", "/nonexistent.yaml"], "swarmnav: error: --scenario /nonexistent.yaml: cannot read"),
    (["sweep", "--param", "theta=0.1,5", "--out", "x.csv"], "swarmnav: error: --param theta: must be in"),
    (["sweep", "--param", "nope=1", "--out", "x.csv"], "swarmnav: error: nope: unknown scenario key"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(message)
    assert len(err.splitlines()) == 1


def test_bad_flag_value_is_a_usage_error():
    with pytest.raises(SystemExit) as info:
        main(["run", "--seed", "-3"])
    assert info.value.code == 2


def test_sigterm_leaves_valid_trace_and_interrupted_results(tmp_path):
    out, trace = tmp_path / "r.json", tmp_path / "t.jsonl"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "world_sim.cli", "run", "--quiet", "--set", "n_sensors=3000",
                             "--set", "area_width=2236", "--set", "area_height=2236", "--set", "max_epochs=100000",
                             "--set", "d_bar=14", "--out", str(out), "--trace", str(trace)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while time.time() < deadline and (not trace.exists() or len(trace.read_text().splitlines()) < 3):
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 130
    r = json.loads(out.read_text())
    assert (r["success"], r["reason"]) == (False, "interrupted")
    lines = trace.read_text().splitlines()
    assert trace.read_text().endswith("\n")
    for line in lines:
        json.loads(line)
    assert len(lines) == r["epochs"] + 1


def test_keygen_refuses_to_replace_a_key_unless_forced(tmp_path, capsys):
    key = tmp_path / "swarm.key"
    assert main(["keygen", "--out", str(key)]) == 0
    first = key.read_text()
    assert main(["keygen", "--out", str(key)]) == 2
    assert capsys.readouterr().err.strip().endswith(f"--out: {key} exists (pass --force to replace it)")
    assert key.read_text() == first
    assert main(["keygen", "--out", str(key), "--force"]) == 0 and key.read_text() != first


@pytest.mark.parametrize("argv, message", [
    (["launch", "--processes", "0"], "swarmnav: error: --processes: must be >= 1, got 0"),
    (["inspect", "--domain", "300"], "swarmnav: error: --domain: must be in [0, 232], got 300"),
    (["bench", "--sizes", "a"], "swarmnav: error: --sizes: expected integers separated by commas, got 'a'"),
])
def test_python_m_cli_gives_subcommand_errors_in_one_line(argv, message):
    """Regression: run as ``python -m world_sim.cli`` the cli is ``__main__``, and a subcommand that imported
    CliError from world_sim.cli raised a second class of that name: a traceback and exit status 1."""
    proc = subprocess.run([sys.executable, "-m", "world_sim.cli", *argv], cwd=ROOT, capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=60)
    assert (proc.returncode, proc.stderr) == (2, message + "\n")
