"""The mission's outputs: every action to the observers, each epoch to the trace and the progress line."""

import numpy as np

from world_sim.mission.core import AskNavigator, EpochRecord, Finish, MissionCore, NextEpoch
from world_sim.mission.outputs import MissionOutputs
from world_sim.mission.results import TraceWriter, read_trace
from world_sim.sim.scenario import Scenario
from world_sim.sim.setup import setup_mission

SMALL = Scenario(n_sensors=30, area_width=200.0, area_height=200.0, target=(150.0, 150.0), max_epochs=12,
                 d_bar=5, robot_range=100.0, seed=2)


class _Log:
    def __init__(self, calls):
        self.calls = calls

    def see(self, action):
        self.calls.append(("see", type(action).__name__))

    def close(self, results):
        self.calls.append(("close", results))


def _run(outputs):
    core = MissionCore.from_setup(setup_mission(SMALL))
    actions = []
    pending = list(core.start(np.full(30, 0.5)))
    while pending:
        a = pending.pop(0)
        actions.append(a)
        outputs.see(a)
        if isinstance(a, AskNavigator):
            pending.extend(core.decided(waypoint=[a.pose[0] + 3, a.pose[1] + 3], controls=[[2.0, 0.0, 2.0]]))
        elif isinstance(a, NextEpoch):
            core.open_epoch()
            pending.extend(core.epoch_closed(np.full(30, 0.5)))
    return core, actions


def test_every_action_reaches_the_observers_and_each_epoch_the_trace_and_progress(tmp_path):
    calls, progress = [], []
    trace = TraceWriter(tmp_path / "t.jsonl", SMALL.to_dict())
    outputs = MissionOutputs(trace=trace, progress=progress.append, observers=[_Log(calls), _Log(calls)])
    core, actions = _run(outputs)
    results = core.results(wall_s=0.0)
    outputs.close(results)
    assert isinstance(actions[-1], Finish)
    names = [type(a).__name__ for a in actions]
    assert calls[:-2] == [c for n in names for c in (("see", n), ("see", n))]
    assert calls[-2:] == [("close", results), ("close", results)]
    records = [a for a in actions if isinstance(a, EpochRecord)]
    assert len(records) == SMALL.max_epochs and progress == [r.progress for r in records]
    _, lines = read_trace(tmp_path / "t.jsonl")
    assert [line["epoch"] for line in lines] == [r.epoch.index for r in records]
    assert trace._fh.closed


def test_nothing_to_write_and_a_mission_that_raised():
    calls = []
    outputs = MissionOutputs(observers=[_Log(calls)])
    _run(outputs)
    outputs.close(None)
    assert calls[-1] == ("close", None) and outputs.trace is None and outputs.progress is None
