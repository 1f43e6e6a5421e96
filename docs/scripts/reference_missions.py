"""Record (or compare) the reference missions a behaviour-preserving refactor must reproduce byte for byte.

    PYTHONPATH=<tree> python docs/scripts/reference_missions.py record DIR [--jobs J]
    PYTHONPATH=<tree> python docs/scripts/reference_missions.py launch DIR
    python docs/scripts/reference_missions.py compare DIR_A DIR_B

``record`` runs ``swarmnav run`` (through ``swarmnav.cli.main``, the stable entry point) on a fixed set of
settings x seeds -- the kernels, both gossips, both weightings, the ML waypoint, packet loss and radio
failures, insiders with and without ``robust``, obstacles, a denser network, a larger theta, smoothing and a
mission that runs out of epochs -- writing ``<name>.json`` (results, ``wall_s`` removed) and
``<name>.jsonl`` (the trace). ``compare`` reports every file that differs.

The references reproduce the paper's surface and the two-message transport: every mission pins
``rbf_smoothing=0``, ``trust=second_source`` and ``dead_end_decisions=0`` (:data:`PINNED`; the defaults are
auto, capped and 12) and every launch ``--no-detect-in-rx`` and
``--dead-after 10`` (:data:`LAUNCH_PINNED`; the defaults are the detection inside the rx and a dead_after
that scales), so they stay comparable with references recorded before those defaults.
"""

from __future__ import annotations

import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

OBST = "obstacles=[[200,130,35],[300,190,30],[120,60,20]]"
#: Scenario keys every reference mission sets first (a setting's own keys come after, and win).
PINNED = ["rbf_smoothing=0", "trust=second_source", "dead_end_decisions=0"]
#: Launch options every reference launch gives.
LAUNCH_PINNED = ["--no-detect-in-rx", "--dead-after", "10"]
SETTINGS: list[tuple[str, list[str], range]] = [
    ("imq", [], range(0, 20)),
    ("gaussian", ["kernel=gaussian"], range(0, 8)),
    ("tps", ["kernel=tps"], range(0, 8)),
    ("unbiased", ["gossip=unbiased"], range(0, 8)),
    ("degree", ["weighting=degree"], range(0, 5)),
    ("ml", ["loc_noise=5", "ml_samples=200"], range(0, 8)),
    ("faults", ["packet_loss=0.3", "failure_fraction=0.3"], range(0, 8)),
    ("insiders", ["insiders=3"], range(0, 5)),
    ("insiders_robust", ["insiders=3", "robust=true"], range(0, 5)),
    ("robust", ["robust=true"], range(0, 4)),
    ("obstacles", [OBST], range(0, 8)),
    ("dense", ["n_sensors=600"], range(0, 4)),
    ("theta", ["theta=0.2"], range(0, 4)),
    ("smoothing", ["rbf_smoothing=0.01"], range(0, 3)),
    ("short", ["max_epochs=30"], range(0, 3)),
    ("fast_fail", ["failure_fraction=0.5", "failure_epoch=5"], range(0, 3)),
]


def _mission(command: list[str], stem: Path, seed: int, sets: list[str]) -> dict:
    """Run ``swarmnav <command>`` writing ``stem``.json and ``stem``.jsonl; return the results."""
    from swarmnav.cli import main

    argv = [*command, "--quiet", "--seed", str(seed), "--out", f"{stem}.json", "--trace", f"{stem}.jsonl"]
    for s in [*PINNED, *sets]:
        argv += ["--set", s]
    try:
        main(argv)
    except SystemExit as exc:
        if exc.code not in (0, 1, None):
            raise
    return json.loads(Path(f"{stem}.json").read_text())


def _one(job: tuple[str, str, list[str], int]) -> str:
    out_dir, name, sets, seed = job
    stem = Path(out_dir) / f"{name}_s{seed}"
    res = _mission(["run"], stem, seed, sets)
    res.pop("wall_s", None)
    Path(f"{stem}.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    return f"{name}_s{seed}: {res['reason']}"


#: Lockstep ROS launches: results (less wall times, the transport's timings and the run's key and domain)
#: and traces must equal the reference too.
LAUNCHES: list[tuple[str, list[str], int]] = [
    ("launch_imq", [], 0),
    ("launch_faults_robust", ["packet_loss=0.2", "insiders=2", "robust=true", "n_sensors=60"], 1),
    ("launch_obstacles", [OBST, "n_sensors=80", "kernel=tps"], 2),
]
_VOLATILE = {"wall_s", "launch", "security"}
# Timing, not the mission: hellos repeat every 0.5 s until a sensor's first rx arrives, and a re-send after
# resend_period brings repeats (ignored tx:hello, tx:repeat, cmd:stale).
_VOLATILE_TRANSPORT = {"discovery_s", "epoch_ms_median", "epoch_ms_p90", "epoch_cycle_ms_median", "resent",
                       "ignored"}


def record_launches(out_dir: str) -> None:
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    for name, sets, seed in LAUNCHES:
        stem = Path(out_dir) / name
        res = _mission(["launch", "--lockstep", *LAUNCH_PINNED], stem, seed, sets)
        for k in _VOLATILE:
            res.pop(k, None)
        for k in _VOLATILE_TRANSPORT:
            res.get("transport", {}).pop(k, None)
        Path(f"{stem}.json").write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
        print(f"{name}: {res['reason']}", flush=True)


def record(out_dir: str, jobs: int) -> None:
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    work = [(out_dir, name, sets, seed) for name, sets, seeds in SETTINGS for seed in seeds]
    with ProcessPoolExecutor(jobs) as pool:
        for line in pool.map(_one, work):
            print(line, flush=True)
    print(f"{len(work)} missions recorded in {out_dir}")


def _defaults() -> dict:
    """The scenario defaults of this script's tree (not of whatever swarmnav the interpreter has installed)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from world_sim.sim.scenario import Scenario

    out = json.loads(json.dumps(Scenario().to_dict()))
    # A key the references pin to the value that was its default is recorded now; it is the old behaviour.
    for kv in PINNED:
        k, v = kv.split("=", 1)
        try:
            out[k] = json.loads(v)
        except ValueError:
            out[k] = v
    return out


def _without_new_defaults(doc, old, defaults: dict, dropped: set):
    """``doc`` with every scenario key that ``old`` lacks and that is at its default removed (``dropped`` gets them)."""
    if isinstance(doc, dict):
        out = {}
        for k, v in doc.items():
            if k == "scenario" and isinstance(v, dict) and isinstance(old, dict) and isinstance(old.get(k), dict):
                extra = {n for n in v if n not in old[k] and n in defaults and v[n] == defaults[n]}
                dropped |= extra
                out[k] = {n: x for n, x in v.items() if n not in extra}
            else:
                out[k] = _without_new_defaults(v, old.get(k) if isinstance(old, dict) else None, defaults, dropped)
        return out
    return doc


def _parsed(path: Path) -> list:
    text = path.read_text()
    return [json.loads(line) for line in text.splitlines()] if path.suffix == ".jsonl" else [json.loads(text)]


def compare(a: str, b: str) -> int:
    """Byte equality, else equality once B's scenario keys that A lacks and that sit at their defaults (or at the
    value :data:`PINNED` gives them) are removed.

    A key added later, at its default, is the old behaviour: results.json and the trace header now record it. So
    is a key whose default changed, pinned to the old one: the results now name it.
    """
    names = sorted({p.name for p in Path(a).iterdir()} | {p.name for p in Path(b).iterdir()})
    bad, tolerated, dropped = [], 0, set()
    defaults = None
    for n in names:
        pa, pb = Path(a) / n, Path(b) / n
        if not pa.exists() or not pb.exists():
            bad.append(n)
        elif pa.read_bytes() != pb.read_bytes():
            defaults = defaults if defaults is not None else _defaults()
            old, new = _parsed(pa), _parsed(pb)
            if len(old) == len(new) and all(_without_new_defaults(y, x, defaults, dropped) == x
                                            for x, y in zip(old, new)):
                tolerated += 1
            else:
                bad.append(n)
    for n in bad:
        print(f"differs: {n}")
    print(f"{len(names) - len(bad) - tolerated} of {len(names)} files byte-equal, {tolerated} equal once the new "
          f"keys at their defaults or pinned are left out ({', '.join(sorted(dropped)) or 'none'}), {len(bad)} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "record":
        jobs = int(sys.argv[sys.argv.index("--jobs") + 1]) if "--jobs" in sys.argv else 2
        record(sys.argv[2], jobs)
    elif len(sys.argv) == 3 and sys.argv[1] == "launch":
        record_launches(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        raise SystemExit(compare(sys.argv[2], sys.argv[3]))
    else:
        raise SystemExit(__doc__)
