"""Is a sweep on Dask slower than on the local pool? The same in-process sweep both ways, side by side.

    python -m swarmnav.tools.sweep_bench [--missions 1000] [--jobs 2] [--repeat 1]

runs ``--missions`` missions (a 30-sensor scenario on a 200 m square, 0.1-0.3 s each here: short missions
make the scheduling's share large) with ``--executor local`` and with ``--executor dask`` (a LocalCluster of
``--jobs`` workers, its start included), alternating which goes first, each into a fresh CSV; checks that the
rows are the same but for their timings; and measures each executor's floor, ``--missions`` missions that do
nothing, on a pool or cluster of the same size: on Dask both as the sweep runs them (a few a task, each row
an event as it finishes) and one a task (a Dask task's scheduling); and the LocalCluster's start. Prints
JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Sequence

from world_sim.sim.scenario import Scenario

__all__ = ["SCENARIO", "measure", "main"]

#: The missions of the benchmark: a 30-sensor swarm on a 200 m square, its target 60 epochs away at most.
SCENARIO = Scenario(n_sensors=30, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=60,
                    robot_range=100.0)


def _nothing(task: Any, should_stop: Any = None) -> None:  # noqa: ARG001
    return None


def _nothing_row(task: Any, should_stop: Any = None) -> dict[str, int]:  # noqa: ARG001
    return {"seed": task}


def _floor_local(n: int, jobs: int) -> float:
    """Seconds per task of ``n`` tasks that do nothing on a warm local pool of ``jobs`` processes."""
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        list(pool.map(_nothing, range(jobs * 4)))  # started and warm
        t0 = time.perf_counter()
        for f in [pool.submit(_nothing, i) for i in range(n)]:
            f.result()
        return (time.perf_counter() - t0) / n


def _floor_dask(n: int, jobs: int) -> tuple[float, float, float]:
    """Seconds to start (and check) a LocalCluster of ``jobs`` workers; once warm, per mission of ``n``
    missions that do nothing run as a sweep runs them, and per task of ``n`` tasks that do nothing."""
    from distributed import as_completed

    from swarmnav.tools.sweep_dask import DaskRunner

    t0 = time.perf_counter()
    with DaskRunner(jobs=jobs) as runner:
        start = time.perf_counter() - t0
        runner.client.gather(runner.client.map(_nothing, range(jobs * 4), pure=False))
        rows: dict[int, Any] = {}
        t0 = time.perf_counter()
        # A row seen as an event and again in its task's result is kept once, as the sweep's writer does.
        runner.run(list(range(n)), _nothing_row, lambda r: rows.setdefault(r["seed"], r), lambda: False)
        per_mission = (time.perf_counter() - t0) / n
        assert sorted(rows) == list(range(n))
        t0 = time.perf_counter()
        for _ in as_completed(runner.client.map(_nothing, range(n), pure=False), loop=runner.client.loop):
            pass
        return start, per_mission, (time.perf_counter() - t0) / n


def measure(missions: int, jobs: int, repeat: int = 1) -> dict[str, Any]:
    """Wall seconds of the same sweep with each executor (median over ``repeat``), their ratio, the floors."""
    from swarmnav.tools.sweep import sweep_grid
    from swarmnav.tools.sweep_dask import chunk_size

    load_at_start = os.getloadavg()
    seeds = range(missions)
    walls: dict[str, list[float]] = {"local": [], "dask": []}
    own: dict[str, list[float]] = {"local": [], "dask": []}  # the missions' own wall_s, summed
    same = True
    for rep in range(repeat):
        order = ("local", "dask") if rep % 2 == 0 else ("dask", "local")
        rows = {}
        with tempfile.TemporaryDirectory(prefix="swarmnav-sweep-bench-") as tmp:
            for executor in order:
                t0 = time.perf_counter()
                rows[executor] = sweep_grid(SCENARIO, {}, seeds=seeds, out=Path(tmp) / f"{executor}.csv", jobs=jobs,
                                            progress=False, executor=executor)
                walls[executor].append(time.perf_counter() - t0)
                own[executor].append(sum(float(r["wall_s"]) for r in rows[executor]))
        strip = [sorted(tuple((k, v) for k, v in r.items() if k not in ("wall_s", "decision_s")) for r in rows[e])
                 for e in ("local", "dask")]
        same = same and strip[0] == strip[1] and len(strip[0]) == missions
    floor_local, (start_dask, floor_dask, floor_task) = _floor_local(missions, jobs), _floor_dask(missions, jobs)

    def median(xs: Sequence[float]) -> float:
        return float(statistics.median(xs))

    local, dask = median(walls["local"]), median(walls["dask"])
    return {"missions": missions, "jobs": jobs, "repeat": repeat, "cpus": os.cpu_count(),
            "load_avg_at_start": load_at_start, "load_avg_at_end": os.getloadavg(),
            "local_s": walls["local"], "dask_s": walls["dask"],
            "missions_wall_s_local": own["local"], "missions_wall_s_dask": own["dask"],
            "ratio_dask_to_local": dask / local, "rows_equal": same,
            "per_mission_s_local": local / missions, "per_mission_s_dask": dask / missions,
            "floor_mission_ms_local": 1000 * floor_local, "floor_mission_ms_dask": 1000 * floor_dask,
            "floor_task_ms_dask_one_a_task": 1000 * floor_task,
            "missions_per_task": chunk_size(missions, jobs),
            "dask_cluster_start_s": start_dask,
            "overhead_ms_per_mission": 1000 * (dask - local) / missions}


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmnav.tools.sweep_bench", description=__doc__.split("\n")[0])
    p.add_argument("--missions", type=int, default=1000)
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    p.add_argument("--repeat", type=int, default=1)
    args = p.parse_args(argv)
    for name in ("missions", "jobs", "repeat"):
        if getattr(args, name) < 1:
            print(f"sweep_bench: --{name}: must be >= 1, got {getattr(args, name)}", file=sys.stderr)
            return 2
    print(json.dumps(measure(args.missions, args.jobs, args.repeat), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
