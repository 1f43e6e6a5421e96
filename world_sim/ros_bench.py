"""``python -m world_sim.ros_bench``: kept as the documented command; the benchmark is :mod:`swarmnav.bench.ros_epoch`."""

from swarmnav.bench.ros_epoch import main

if __name__ == "__main__":
    raise SystemExit(main())
