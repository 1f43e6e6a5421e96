"""The shadows figure: its missions are the sweep's, and what it draws as used never crosses a disc."""

import numpy as np

from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import load_scenario
from world_sim.sim.shadows import as_discs, segments_blocked
from swarmnav.tools.discs import coverage_obstacles
from swarmnav.figures.shadows import FIGURE_COVERAGE, shadow_panels
from tests.swarmnav.figures.cases import REDUCED


def test_the_panels_are_the_sweeps_missions_and_draw_no_used_link_through_a_disc(drawn):
    _, data = drawn
    base = load_scenario(None, {k: v for k, v in (i.split("=") for i in REDUCED)}, seed=3)
    obstacles = coverage_obstacles(base, FIGURE_COVERAGE, 3)
    assert data["shadows_network"]["obstacles"] == [list(o) for o in obstacles]
    scenario, panels = shadow_panels(base)
    for p, drawn_panel in zip(panels, data["shadows_network"]["panels"]):
        ref = run_mission(scenario.replace(obstacles_block_radio=p["block"]))
        assert (p["epochs"], p["first_aware_epoch"], p["path_ratio"]) == \
            (ref["epochs"], ref["first_aware_epoch"], ref["path_ratio"]) == \
            (drawn_panel["epochs"], drawn_panel["first_aware_epoch"], drawn_panel["path_ratio"])
    pos = np.asarray(panels[1]["positions"])
    links, blocked = np.asarray(panels[1]["links"]), np.asarray(panels[1]["blocked"]).reshape(-1, 2, 2)
    discs = as_discs(obstacles)
    assert links.size and not segments_blocked(pos[links[:, 0]], pos[links[:, 1]], discs).any()
    assert blocked.size and segments_blocked(blocked[:, 0], blocked[:, 1], discs).all()
    assert panels[0]["blocked"] == []
