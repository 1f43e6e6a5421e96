"""The swarmnav command line: outputs, and one-line errors with exit status 2."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarmnav.cli import main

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
    (["run", "--set", "kernal=imq"], "swarmnav: error: kernal: unknown scenario key in --set (did you mean kernel?)"),
    (["run", "--set", "zzzzz=1"], "swarmnav: error: zzzzz: unknown scenario key in --set (none is close; "
                                  "README's scenario table lists every key)"),
    (["run", "--set", "theta"], "swarmnav: error: --set 'theta': expected key=value"),
    (["run", "--scenario", "/nonexistent.yaml"], "swarmnav: error: --scenario /nonexistent.yaml: cannot read"),
    (["sweep", "--param", "theta=0.1,5", "--out", "x.csv"], "swarmnav: error: --param theta: must be in"),
    (["sweep", "--param", "nope=1", "--out", "x.csv"], "swarmnav: error: nope: unknown scenario key in --param"),
    (["sweep", "--param", "thetta=1", "--out", "x.csv"],
     "swarmnav: error: thetta: unknown scenario key in --param (did you mean theta?)"),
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


@pytest.mark.parametrize("argv, line", [
    (["run", "--seed", "-1"], "swarmnav run: error: argument --seed: expected a non-negative integer, got '-1' "
                              "(see swarmnav run --help)"),
    (["bogus"], "swarmnav: error: argument COMMAND: invalid choice: 'bogus' (choose from 'run', 'keygen', "
                "'launch', 'worker', 'inspect', 'figures', 'sweep', 'bench', 'replay') (see swarmnav --help)"),
    (["run", "--nope"], "swarmnav: error: unrecognized arguments: --nope (see swarmnav --help)"),
])
def test_a_usage_error_is_one_line(argv, line, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2 and capsys.readouterr().err == line + "\n"


def test_an_unknown_key_in_a_scenario_file_names_the_file_and_the_nearest_key(tmp_path, capsys):
    path = tmp_path / "mine.yaml"
    path.write_text("thetaa: 0.2\n")
    assert main(["run", "--scenario", str(path)]) == 2
    assert capsys.readouterr().err == \
        f"swarmnav: error: thetaa: unknown scenario key in --scenario {path} (did you mean theta?)\n"


def test_sigterm_leaves_valid_trace_and_interrupted_results(tmp_path):
    out, trace = tmp_path / "r.json", tmp_path / "t.jsonl"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "swarmnav.cli", "run", "--quiet", "--set", "n_sensors=3000",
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


def test_keygen_for_a_node_writes_only_its_topic_keys_derived_from_the_master(tmp_path, capsys):
    from msgs_json.keys import TopicKeys, keys_for, load_key

    master = tmp_path / "swarm.key"
    assert main(["keygen", "--out", str(master)]) == 0
    swarm = load_key(master)
    capsys.readouterr()
    for role, name, topics in (("sensor:7", "s7.key", 3), ("sensor:0-49", "w.key", 150), ("navigator", "nav.key", 3)):
        out = tmp_path / name
        assert main(["keygen", "--for", role, "--master", str(master), "--out", str(out)]) == 0
        assert capsys.readouterr().out == (f"wrote the topic keys of {role} ({topics} topics, swarm key "
                                           f"{swarm.fingerprint}) to {out}\n")
        assert oct(out.stat().st_mode & 0o777) == "0o600"
        got = load_key(out)
        assert isinstance(got, TopicKeys) and got == keys_for(swarm, role)


@pytest.mark.parametrize("extra, message", [
    (["--for", "sensor:7"], "--for and --master: give both (a node's topic keys derive from the swarm key) or neither"),
    (["--master", "{master}"], "--for and --master: give both"),
    (["--for", "world", "--master", "{master}"],
     "--for: expected sensor:<ids> (e.g. sensor:7 or sensor:0-49) or navigator, got 'world'"),
    (["--for", "sensor:1", "--master", "{nav}"], "--master: key file {nav}: holds the topic keys of navigator, not the "
                                                 "swarm key"),
    (["--for", "sensor:1", "--master", "{missing}"], "--master: key file {missing}: cannot read: No such file"),
])
def test_keygen_for_refuses_bad_arguments_in_one_line(tmp_path, capsys, extra, message):
    master, nav, missing = tmp_path / "swarm.key", tmp_path / "nav.key", tmp_path / "none.key"
    assert main(["keygen", "--out", str(master)]) == 0
    assert main(["keygen", "--for", "navigator", "--master", str(master), "--out", str(nav)]) == 0
    capsys.readouterr()
    names = {"master": master, "nav": nav, "missing": missing}
    argv = ["keygen", "--out", str(tmp_path / "out.key")] + [a.format(**names) for a in extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"swarmnav: error: {message.format(**names)}") and err.count("\n") == 1, err
    assert not (tmp_path / "out.key").exists()


@pytest.mark.parametrize("argv, message", [
    (["launch", "--processes", "0"], "swarmnav: error: --processes: must be >= 1, got 0"),
    (["inspect", "--domain", "300"], "swarmnav: error: --domain: must be in [0, 232], got 300"),
    (["bench", "--sizes", "a"], "swarmnav: error: --sizes: expected integers separated by commas, got 'a'"),
])
def test_python_m_cli_gives_subcommand_errors_in_one_line(argv, message):
    """Regression: run as ``python -m swarmnav.cli`` the cli is ``__main__``, and a subcommand that imported
    CliError from swarmnav.cli raised a second class of that name: a traceback and exit status 1."""
    proc = subprocess.run([sys.executable, "-m", "swarmnav.cli", *argv], cwd=ROOT, capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=60)
    assert (proc.returncode, proc.stderr) == (2, message + "\n")


# ---------------------------------------------------------------------------- output paths, checked first
def _output_cases(tmp):
    missing = tmp / "missing" / "r.json"
    a_file = tmp / "a_file"
    a_file.write_text("x")
    sweep_dir = tmp / "s.csv.summary.md"
    sweep_dir.mkdir()
    return [
        (["run", "--out", str(missing)], f"--out: {missing}: directory {missing.parent} does not exist"),
        (["run", "--out", str(tmp)], f"--out: {tmp} is a directory"),
        (["run", "--trace", str(tmp / "missing" / "t.jsonl")],
         f"--trace: {tmp / 'missing' / 't.jsonl'}: directory {tmp / 'missing'} does not exist"),
        (["run", "--trace", str(a_file / "t.jsonl")],
         f"--trace: {a_file / 't.jsonl'}: directory {a_file} is not a directory"),
        (["run", "--figure", str(tmp)], f"--figure: {tmp} is a directory"),
        (["run", "--figure", str(tmp / "f.pdfx")],
         f"--figure: {tmp / 'f.pdfx'}: matplotlib cannot write '.pdfx' files (use one of "),
        (["run", "--figure", str(tmp / "mission")], f"--figure: {tmp / 'mission'}: no file suffix to name the format"),
        (["launch", "--out", str(missing)], f"--out: {missing}: directory {missing.parent} does not exist"),
        (["launch", "--trace", str(tmp)], f"--trace: {tmp} is a directory"),
        (["launch", "--figure", str(tmp / "f.pdfx")], f"--figure: {tmp / 'f.pdfx'}: matplotlib cannot write"),
        (["sweep", "--param", "theta=0.2", "--out", str(tmp / "missing" / "s.csv")],
         f"--out: {tmp / 'missing' / 's.csv'}: directory {tmp / 'missing'} does not exist"),
        (["sweep", "--param", "theta=0.2", "--out", str(tmp)], f"--out: {tmp} is a directory"),
        (["sweep", "--param", "theta=0.2", "--out", str(tmp / "s.csv")], f"--out: {sweep_dir} is a directory"),
        (["figures", "--out", str(tmp / "missing" / "figs")],
         f"--out: {tmp / 'missing' / 'figs'}: directory {tmp / 'missing'} does not exist"),
        (["figures", "--out", str(a_file)], f"--out: {a_file} is not a directory"),
        (["figures", "--out", str(tmp / "figs"), "--data", str(tmp / "missing" / "n.json")],
         f"--data: {tmp / 'missing' / 'n.json'}: directory {tmp / 'missing'} does not exist"),
        (["keygen", "--out", str(tmp / "missing" / "swarm.key")],
         f"--out: {tmp / 'missing' / 'swarm.key'}: directory {tmp / 'missing'} does not exist"),
    ]


def test_every_output_path_is_checked_before_any_work_and_nothing_is_created(tmp_path, capsys):
    """Regression: ``--out /nonexistent/dir/r.json`` created the directory; ``--out /tmp`` ran the whole mission
    and then failed on a temporary file; ``--figure f.pdfx`` wrote a PNG under that name."""
    for argv, message in _output_cases(tmp_path):
        before = sorted(tmp_path.rglob("*"))
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith(f"swarmnav: error: {message}") and err.count("\n") == 1, (argv, err)
        assert sorted(tmp_path.rglob("*")) == before, argv  # nothing created, not even the figures' --out


def test_a_figure_is_written_in_the_format_its_suffix_names(tmp_path, capsys):
    fig = tmp_path / "mission.pdf"
    assert main(["run", "--quiet", "--seed", "1", "--set", "max_epochs=20", "--figure", str(fig)]) == 0
    assert fig.read_bytes()[:5] == b"%PDF-"
    assert "success=" in capsys.readouterr().out


# ---------------------------------------------------------------------------- --version and --help
def test_version_is_the_distributions_else_the_source_trees(capsys, monkeypatch):
    import importlib.metadata
    import tomllib

    from swarmnav.cli import version

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out == f"swarmnav {importlib.metadata.version('swarmnav')}\n"

    def not_installed(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", not_installed)
    assert version() == tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]


def test_help_is_plain_text():
    """Regression: --help started with the module docstring's markup (````swarmnav``: the command line.``)."""
    proc = subprocess.run([sys.executable, "-m", "swarmnav.cli", "--help"], cwd=ROOT, capture_output=True,
                          text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=60)
    assert proc.returncode == 0
    description = proc.stdout.split("\n\n")[1]
    assert description == "GPS-denied path planning by a mobile sensor network (Jha et al. 2016), on ROS 2."
    assert "``" not in proc.stdout and ":class:" not in proc.stdout
    # Its paragraphs keep their line breaks (RawDescriptionHelpFormatter).
    assert "exit status 2.\n" in proc.stdout and "--version" in proc.stdout


def test_a_reader_that_goes_away_is_no_error(tmp_path):
    """`swarmnav run | head -0`: the closed pipe gives exit 0 and no traceback, not 'Broken pipe' or 120."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "swarmnav.cli", "run", "--set", "max_epochs=3",
                             "--out", str(tmp_path / "r.json")], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the summary line is written
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err.decode()
    assert b"Traceback" not in err and b"Broken pipe" not in err and b"Exception ignored" not in err


def _readme_commands() -> list[tuple[str, set[str]]]:
    """(command, the flags its synopsis shows) of each line of README's "Commands" block."""
    block = (ROOT / "README.md").read_text().split("## Commands", 1)[1].split("```")[1]
    out: list[tuple[str, set[str]]] = []
    for line in block.splitlines():
        head = re.match(r"(swarmnav \w+|python -m [\w.]+)", line)
        if head:
            out.append((head.group(1), set()))
        if out:
            out[-1][1].update(re.findall(r"(--[a-z][a-z-]*)", line))
    return out


@pytest.mark.parametrize("command, flags", _readme_commands(), ids=lambda v: v if isinstance(v, str) else "")
def test_every_command_of_the_readme_synopsis_answers_help_with_its_flags(command, flags):
    exe = command.split()
    argv = [sys.executable, *exe[1:]] if exe[0] == "python" else [sys.executable, "-m", "swarmnav.cli", *exe[1:]]
    out = subprocess.run([*argv, "--help"], capture_output=True, text=True, timeout=60, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0 and out.stdout.startswith("usage:"), (out.stdout[:200], out.stderr[-500:])
    assert sorted(f for f in flags if f not in out.stdout) == []
