"""``python -m world_sim.ros_bench``: kept as the documented command; the benchmark is :mod:`world_sim.ros.bench`."""

from world_sim.ros.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
