"""CPU time per lockstep epoch of every process and thread: a launch at N beside the bare-rclpy floor.

    PYTHONPATH=<tree> python docs/scripts/epoch_cpu.py mission [--sensors 150] [--window 8] [--no-auth]
    PYTHONPATH=<tree> python docs/scripts/epoch_cpu.py floor [--sensors 150] [--window 6] [--unsigned-sizes]

``mission`` starts ``swarmnav launch --lockstep`` of the default scenario at N with a slow robot
(``v_max`` 1, ``v_min`` 0.5, ``max_epochs`` 3000: a long run of epochs, few decision points), waits until
its trace holds 20 epochs, then reads utime + stime of each process and thread from /proc over ``--window``
seconds and divides by the epochs the trace gained (the trace costs the world a line per epoch). ``floor``
runs :func:`swarmnav.bench.ros_floor.measure_floor` (String messages of the signed mission's sizes, 1200 epochs)
and divides the window's CPU by the epochs its median epoch time implies. Threads are named as the kernel
names them: ``python`` (the interpreter's), ``dds.shm.*`` (Fast DDS's shared-memory receive thread),
``dds.ev.*`` (its event thread: heartbeats and acknowledgements), and so on. The machine's 1-minute load is
printed: on a shared machine only comparisons within one run mean much.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_TICK = os.sysconf("SC_CLK_TCK")


def _children(pid: int) -> list[int]:
    out = [pid]
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry))
    return out


def _threads(pid: int) -> dict[tuple[str, str], float]:
    """(tid, name) -> CPU seconds so far."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            stat = Path(f"/proc/{pid}/task/{tid}/stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        out[(tid, stat[stat.index("(") + 1:stat.rindex(")")])] = (int(fields[11]) + int(fields[12])) / _TICK
    return out


def _label(pid: int, root: int) -> str:
    argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    if pid == root:
        return "main (world + navigator)" if b"swarmnav.cli" in argv else "main (floor hub)"
    flag = b"--ids" if b"--ids" in argv else b"--floor-worker"
    ids = argv[argv.index(flag) + 1].decode() if flag in argv else "?"
    return f"worker {ids}" if b"sensor_agent.host" in argv else f"floor worker {ids}"


def _sample(pids: list[int]) -> dict[int, dict[tuple[str, str], float]]:
    return {p: _threads(p) for p in pids}


def _report(labels: dict[int, str], before: dict, after: dict, epochs: float, label: str) -> None:
    print(f"{label}: {epochs:.0f} epochs in the window; 1-minute load {os.getloadavg()[0]:.1f}")
    total = 0.0
    for pid in before:
        spent = {k: after[pid].get(k, v) - v for k, v in before[pid].items()}
        proc = sum(spent.values())
        total += proc
        print(f"  {labels[pid]:32s} {1000 * proc / epochs:6.2f} ms CPU per epoch")
        for (_, name), v in sorted(spent.items(), key=lambda kv: -kv[1]):
            if v > 0:
                print(f"      {name:20s} {1000 * v / epochs:6.2f}")
    print(f"  total {1000 * total / epochs:.2f} ms CPU per epoch")


def mission(n: int, window: float, auth: bool) -> None:
    with tempfile.TemporaryDirectory(prefix="epoch-cpu-") as tmp:
        trace = Path(tmp) / "trace.jsonl"
        argv = [sys.executable, "-m", "swarmnav.cli", "launch", "--lockstep", "--set", f"n_sensors={n}", "--set",
                "v_max=1", "--set", "v_min=0.5", "--set", "max_epochs=3000", "--quiet", "--trace", str(trace),
                "--out", str(Path(tmp) / "r.json")] + ([] if auth else ["--no-auth"])
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            def epochs() -> int:
                return sum(1 for _ in trace.open()) if trace.exists() else 0

            while epochs() < 20:
                if proc.poll() is not None:
                    raise SystemExit(f"epoch_cpu: the launch ended early (exit status {proc.returncode})")
                time.sleep(0.2)
            pids = _children(proc.pid)
            labels = {p: _label(p, proc.pid) for p in pids}
            before, e0 = _sample(pids), epochs()
            time.sleep(window)
            after, e1 = _sample(pids), epochs()
        finally:
            proc.terminate()
            proc.wait(timeout=60)
    _report(labels, before, after, e1 - e0, f"mission N={n} auth={'on' if auth else 'off'}")


def floor(n: int, window: float, signed: bool) -> None:
    code = ("import json, sys\nfrom swarmnav.launch.launcher import use_tuned_dds_profile\nuse_tuned_dds_profile()\n"
            "from swarmnav.bench.ros_floor import measure_floor\n"
            f"print(json.dumps(measure_floor({n}, 1200, 2, signed_sizes={signed})), flush=True)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    time.sleep(8.0)  # discovery and the hellos' drain
    pids = _children(proc.pid)
    labels = {p: _label(p, proc.pid) for p in pids}
    before = _sample(pids)
    time.sleep(window)
    after = _sample(pids)
    out = json.loads(proc.stdout.readline())
    proc.wait()
    _report(labels, before, after, window * 1000 / out["epoch_ms_median"],
            f"floor N={n} {'signed' if signed else 'unsigned'} sizes (median epoch {out['epoch_ms_median']:.1f} ms)")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("what", choices=("mission", "floor"))
    p.add_argument("--sensors", type=int, default=150)
    p.add_argument("--window", type=float, default=None, help="seconds sampled (default 8 mission, 6 floor)")
    p.add_argument("--no-auth", action="store_true", help="mission: unsigned")
    p.add_argument("--unsigned-sizes", action="store_true", help="floor: the unsigned messages' sizes")
    args = p.parse_args(argv)
    if args.sensors < 1:
        p.error(f"--sensors: must be >= 1, got {args.sensors}")
    if args.what == "mission":
        mission(args.sensors, args.window or 8.0, not args.no_auth)
    else:
        floor(args.sensors, args.window or 6.0, not args.unsigned_sizes)
    return 0


if __name__ == "__main__":
    sys.exit(main())
