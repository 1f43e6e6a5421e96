"""swarmnav figures: every PNG from seeded runs, deterministic data, and the pieces behind the figures."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from world_sim.cli import build_parser, main
from world_sim.tools.drawing import voronoi_cells
from world_sim.tools.figures import (FIGURES, FigureSettings, best_neighbour_hops, frozen_network, make_figures,
                                   progress_series, recording_plans)
from world_sim.mission.runner import run_mission
from world_sim.sim.scenario import load_scenario

PNG = b"\x89PNG\r\n\x1a\n"
# A lighter mission than the paper's (fewer RRT iterations, shorter budget); still reaches the target.
REDUCED = ["plan_iterations=1500", "max_epochs=400"]


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    data = out / "data.json"
    argv = ["figures", "--quick", "--seed", "3", "--out", str(out), "--data", str(data)]
    for item in REDUCED:
        argv += ["--set", item]
    assert main(argv) == 0
    return out, json.loads(data.read_text())


def test_every_figure_is_a_png(drawn):
    out, _ = drawn
    for name in FIGURES:
        blob = (out / f"{name}.png").read_bytes()
        assert blob[:8] == PNG, name
        assert len(blob) > 20_000, name  # a drawn figure, not an empty canvas
    assert not list(out.glob(".*.png")), "temporary files left behind"


def test_fig5_data_is_the_missions_and_is_deterministic(drawn):
    _, data = drawn
    scenario = load_scenario(None, {k: v for k, v in (i.split("=") for i in REDUCED)}, seed=3)
    again = progress_series(run_mission(scenario.replace(kernel="imq"), keep_decisions=True))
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


def test_best_neighbour_hops_climb_to_the_maximum():
    pos = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0], [100.0, 0.0]])
    belief = np.array([0.1, 0.2, 0.15, 0.9, 1.0])
    # From 0: 1 is the only higher neighbour within 12; from 1, nothing within 12 is higher than 0.2.
    assert best_neighbour_hops(pos, belief, 0, radius=12.0).tolist() == [0, 1]
    # Within 25 the best neighbour of 1 is 3; 4 is out of range of everyone.
    assert best_neighbour_hops(pos, belief, 0, radius=25.0).tolist() == [0, 1, 3]


@pytest.mark.parametrize("kwargs, message", [
    (dict(positions=np.zeros(3), belief=np.zeros(3), start=0, radius=1.0), r"positions: expected shape \(N, 2\)"),
    (dict(positions=np.zeros((3, 2)), belief=np.zeros(2), start=0, radius=1.0), r"belief: expected shape \(3,\)"),
    (dict(positions=np.zeros((3, 2)), belief=np.zeros(3), start=3, radius=1.0), r"start: expected an index"),
    (dict(positions=np.zeros((3, 2)), belief=np.zeros(3), start=0, radius=0.0), r"radius: must be > 0"),
])
def test_best_neighbour_hops_rejects_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        best_neighbour_hops(**kwargs)


def test_voronoi_cells_tile_the_area():
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, [300, 200], size=(40, 2))
    cells = voronoi_cells(pts, width=300, height=200)

    def area(poly):
        x, y = poly[:, 0], poly[:, 1]
        return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))

    assert_allclose(sum(area(c) for c in cells), 300 * 200, rtol=1e-9)
    for c, p in zip(cells, pts):
        assert np.all((c >= -1e-9) & (c <= np.array([300, 200]) + 1e-9))
        # Each point is nearer to its own cell's vertices than any other point is (Voronoi property).
        d_own = np.linalg.norm(c - p, axis=1)
        d_all = np.linalg.norm(c[:, None, :] - pts[None], axis=2).min(axis=1)
        assert_allclose(d_own, d_all, rtol=1e-9, atol=1e-9)


def test_voronoi_cells_rejects_one_point():
    with pytest.raises(ValueError, match=r"points: expected shape \(N, 2\) with N >= 2"):
        voronoi_cells(np.zeros((1, 2)), width=1.0, height=1.0)


def test_frozen_network_is_seeded():
    s = load_scenario(None, {}, seed=4)
    a, b = frozen_network(s, epochs_after=5), frozen_network(s, epochs_after=5)
    assert a.epoch == b.epoch and a.epoch >= a.first_detection + 5
    assert np.array_equal(a.belief, b.belief) and np.array_equal(a.steady_belief, b.steady_belief)
    assert a.detected.any()


def test_recording_plans_restores_the_planner_and_records_every_leg():
    import robot_navigator.navigator as nav

    before = nav.plan_path
    s = load_scenario(None, {"plan_iterations": "800", "max_epochs": "300"}, seed=2)
    with recording_plans() as calls:
        r = run_mission(s, keep_decisions=True)
    assert nav.plan_path is before
    assert len(calls) == len(r["_decisions"]) == len(r["waypoints"])
    for call, d in zip(calls, r["_decisions"]):
        assert_allclose(call.goal, d["decision"].waypoint)
        assert call.plan is d["decision"].plan


def test_only_and_unknown_figure(tmp_path):
    s = load_scenario(None, {}, seed=1)
    data = make_figures(s, tmp_path, settings=FigureSettings.quick(), only=["fig2_voronoi"])
    assert [p.name for p in tmp_path.glob("*.png")] == ["fig2_voronoi.png"]
    assert "fig2_voronoi" in data and "fig5_progress" not in data
    with pytest.raises(ValueError, match=r"only: unknown figure\(s\) fig3"):
        make_figures(s, tmp_path, only=["fig3"])


def test_cli_adds_the_figure_options():
    args = build_parser().parse_args(["figures", "--quick", "--only", "fig8_theta", "--set", "theta=0.1"])
    assert (args.out, args.quick, args.only, args.overrides) == ("docs/figures", True, ["fig8_theta"],
                                                                   ["theta=0.1"])
    with pytest.raises(SystemExit) as info:  # --only takes the figures' names only: a usage error
        build_parser().parse_args(["figures", "--only", "fig3"])
    assert info.value.code == 2


def test_fig2_texts_do_not_overlap(monkeypatch, tmp_path):
    """Regression: in docs/figures/fig2_voronoi.png panel (a)'s second title line ran into panel (b)'s, and
    (a)'s colour-bar label into (b)'s y label. No text of the figure (suptitle, panel titles, axis and
    colour-bar labels, drawn tick labels) may come within 2 points of a text of another panel or of the
    suptitle. The figure as ``swarmnav figures`` draws it (default scenario and settings, seed 0)."""
    from world_sim.tools import drawing as figures

    drawn = []
    monkeypatch.setattr(figures, "save_figure", lambda fig, path, **kw: drawn.append(fig))
    make_figures(load_scenario(None, {}, seed=0), tmp_path, settings=FigureSettings(), only=["fig2_voronoi"])
    (fig,) = drawn
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    main_axes = [ax for ax in fig.axes if ax.get_legend() is not None]
    assert len(main_axes) == 2

    def drawn_ticklabels(axis):
        # Only ticks inside the view interval are drawn; get_ticklabels() also lists ones beyond it.
        lo, hi = sorted(axis.get_view_interval())
        out = []
        for locs, ticks in ((axis.get_majorticklocs(), axis.get_major_ticks),
                            (axis.get_minorticklocs(), axis.get_minor_ticks)):
            for loc, tick in zip(locs, ticks(len(locs))):
                if lo * (1 - 1e-9) - 1e-12 <= loc <= hi * (1 + 1e-9) + 1e-12:
                    out += [tick.label1, tick.label2]
        return out

    def texts(ax):
        out = [ax.title, ax.xaxis.label, ax.yaxis.label] + drawn_ticklabels(ax.xaxis) + drawn_ticklabels(ax.yaxis)
        return [t for t in out if t.get_visible() and t.get_text()]

    # The colour bars, figure-level or inset, each belongs to the panel on its left.
    bars = [c for c in fig.axes if c not in main_axes] + [c for ax in main_axes for c in ax.child_axes]
    x0 = {id(a): a.get_window_extent(renderer).x0 for a in main_axes + bars}
    groups = [[fig._suptitle]]
    for ax in main_axes:
        mine = [c for c in bars if max((a for a in main_axes if x0[id(a)] < x0[id(c)]), key=lambda a: x0[id(a)]) is ax]
        assert len(mine) == 1, "one colour bar right of each panel"
        groups.append(texts(ax) + texts(mine[0]))
    # Texts that merely touch read as one: keep 2 points between them.
    pad = 2.0 * fig.dpi / 72.0
    boxes = [[t.get_window_extent(renderer).padded(pad / 2) for t in g] for g in groups]
    for i in range(len(groups)):
        for j in range(i + 1, len(groups)):
            for a, ta in zip(boxes[i], groups[i]):
                for b, tb in zip(boxes[j], groups[j]):
                    assert not a.overlaps(b), (ta.get_text()[:60], tb.get_text()[:60])
    import matplotlib.pyplot as plt

    plt.close(fig)
