"""``swarmnav replay BAG``: a mission's results and figure from its bag alone (:mod:`world_sim.record.replay`)."""

from __future__ import annotations

import argparse

from world_sim.record.replay import read_bag, replay_results

__all__ = ["add_replay_arguments", "run_replay"]


def add_replay_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="DIR", help="a bag of swarmnav run/launch --bag")
    p.add_argument("--figure", metavar="mission.png", help="draw the mission from the bag")
    p.add_argument("--out", metavar="results.json", help="write the results the bag shows here (atomically)")


def run_replay(args: argparse.Namespace) -> int:
    """``swarmnav replay``: exit status 0, or 2 for a bad bag."""
    from world_sim.mission.results import write_results
    from world_sim.record import messages as m

    scenario, by_topic = read_bag(args.bag)  # a bad bag: BagError, one line from the command line
    results = replay_results(scenario, by_topic)
    if args.out:
        write_results(args.out, results)
    if args.figure:
        from world_sim.record.figure import mission_figure

        clouds = by_topic["/world/swarm"]
        positions, beliefs = m.cloud_of(clouds[-1][1]) if clouds else (None, None)
        mission_figure(results, args.figure, final_positions=positions, final_beliefs=beliefs)
    ratio = results["path_ratio"]
    print(f"success={results['success']} reason={results['reason']} epochs={results['epochs']} "
          f"waypoints={len(results['waypoints'])} path_ratio={'n/a' if ratio is None else f'{ratio:.3f}'} "
          f"final_distance={results['final_distance']:.1f} messages={sum(results['bag'].values())}")
    return 0
