"""The figures' data: the navigator's own missions, surfaces and plans, deterministic per seed."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import load_scenario
from swarmnav.figures.analyses import FIGURES, FigureSettings, make_figures
from swarmnav.figures.missions import progress_series
from tests.swarmnav.figures.cases import REDUCED


def test_fig5_data_is_the_missions_and_is_deterministic(drawn):
    _, data = drawn
    scenario = load_scenario(None, {k: v for k, v in (i.split("=") for i in REDUCED)}, seed=3)
    assert scenario.rbf_smoothing == "auto"  # the default; the paper's figures pin its own surface, 0
    again = progress_series(run_mission(scenario.replace(kernel="imq", rbf_smoothing=0.0), keep_decisions=True))
    assert again == {k: data["fig5_progress"][k] for k in again}
    assert data["fig5_progress"]["T"] == list(range(1, len(again["nu_w"]) + 1))
    # The robot chose its first waypoint from where it started.
    (sx, sy), (tx, ty) = scenario.robot_start, scenario.target
    assert_allclose(again["robot_distance"][0], np.hypot(tx - sx, ty - sy), rtol=1e-12)



def test_fig4_surfaces_are_the_navigators(drawn):
    _, data = drawn
    panels = data["fig4_surfaces"]["panels"]
    assert 1 <= len(panels) <= 4
    for p in panels:
        # The surface redrawn from the decision gives the navigator's nu_W at its waypoint ...
        assert_allclose(p["F_at_waypoint"], p["nu_w"], rtol=1e-9, atol=1e-300)
        # ... and nothing on the figure's grid beats it by more than rounding (the waypoint is argmax F).
        assert p["F_grid_max"] <= p["nu_w"] * (1 + 1e-9)



def test_rrt_figures_redraw_the_plan_the_robot_used(drawn):
    _, data = drawn
    for name in ("fig6_rrt", "fig7_rrt_obstacles"):
        d = data[name]
        assert d["replan_identical"] and d["tree_edges"] > 0
        assert d["path_length"] >= d["straight_length"] - 5.0  # the goal tolerance
    # Fig. 7's default obstacles include one across the drawn leg of the obstacle-free run.
    assert len(data["fig7_rrt_obstacles"]["obstacles"]) == 3



def test_fig8_and_fig9_cover_their_parameters(drawn):
    _, data = drawn
    assert [s["theta"] for s in data["fig8_theta"]] == [0.02, 0.2, 0.8]
    fig9 = data["fig9_ml_paths"]
    assert (fig9["noise"], fig9["samples"], fig9["theta"]) == (10.0, 60, 0.8)
    assert [r["seed"] for r in fig9["runs"]] == [3]



def test_fig2_fixed_point_hops_reach_a_detecting_sensor(drawn):
    _, data = drawn
    d = data["fig2_voronoi"]
    steady = d["steady"]
    # Proposition 4.1.2 on a frozen network at its fixed point: no positive local maximum but the detectors,
    # so every hop sequence that starts at a positive belief ends at a detecting sensor.
    assert steady["non_detecting_local_maxima"] == []
    for hops, beliefs, ends in zip(steady["hops"], steady["hop_beliefs"], steady["hop_end_detects"]):
        assert np.all(np.diff(beliefs) > 0)
        assert ends == (beliefs[0] > 0)
        if ends:
            assert hops[-1] in d["detecting"]



def test_only_and_unknown_figure(tmp_path):
    s = load_scenario(None, {}, seed=1)
    data = make_figures(s, tmp_path, settings=FigureSettings.quick(), only=["fig2_voronoi"])
    assert [p.name for p in tmp_path.glob("*.png")] == ["fig2_voronoi.png"]
    assert "fig2_voronoi" in data and "fig5_progress" not in data
    with pytest.raises(ValueError, match=r"only: unknown figure\(s\) fig3"):
        make_figures(s, tmp_path, only=["fig3"])



def test_every_figure_is_drawn_once_in_the_order_of_figures(drawn):
    out, data = drawn
    drawn_names = [n for n in data["timings"] if n not in ("missions", "total")]
    assert [f for n in drawn_names for f in n.split("+")] == list(FIGURES)
    assert {p.stem for p in out.glob("*.png")} >= set(FIGURES)


def test_the_tracking_figure_is_the_two_loops_missions(drawn):
    _, data = drawn
    d = data["fig_tracking"]
    assert (d["actuation_noise"], d["odometry_noise"]) == (0.1, 0.1)
    scenario = load_scenario(None, {k: v for k, v in (i.split("=") for i in REDUCED)}, seed=3)
    from swarmnav.figures.analyses import TRACKING_OBSTACLES

    for run in d["runs"]:
        again = run_mission(scenario.replace(obstacles=TRACKING_OBSTACLES, actuation_noise=0.1, odometry_noise=0.1,
                                             tracking=run["tracking"], escape_turn="away", margin_sigmas=3.0))
        assert again["tracking_error"] == run["tracking_error"] and again["collisions"] == run["collisions"]
    open_run, closed_run = d["runs"]
    assert open_run["inflated_last"] == []
    radii = [r for _, _, r in closed_run["inflated_last"]]
    assert len(radii) == 3 and all(r > r0 for r, (_, _, r0) in zip(radii, TRACKING_OBSTACLES))
