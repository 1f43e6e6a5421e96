"""Drawing: Voronoi cells, the layout of Fig. 2, the atomic PNG write."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from world_sim.sim.scenario import load_scenario
from swarmnav.figures.analyses import FigureSettings, make_figures
from swarmnav.figures.drawing import voronoi_cells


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



def test_fig2_texts_do_not_overlap(monkeypatch, tmp_path):
    """Regression: in docs/figures/fig2_voronoi.png panel (a)'s second title line ran into panel (b)'s, and
    (a)'s colour-bar label into (b)'s y label. No text of the figure (suptitle, panel titles, axis and
    colour-bar labels, drawn tick labels) may come within 2 points of a text of another panel or of the
    suptitle. The figure as ``swarmnav figures`` draws it (default scenario and settings, seed 0)."""
    import swarmnav.figures.drawing as figures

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



def test_save_figure_writes_the_png_atomically_and_closes_the_figure(tmp_path):
    import os

    import matplotlib.pyplot as plt

    from msgs_json.files import default_file_mode
    from world_sim.record.figure import save_figure

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    path = tmp_path / "sub" / "line.png"
    save_figure(fig, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert os.stat(path).st_mode & 0o777 == default_file_mode()
    assert not plt.fignum_exists(fig.number)
    assert [p.name for p in path.parent.iterdir()] == ["line.png"]

    def broken(*args, **kwargs):
        raise RuntimeError("disk on fire")

    # A failing draw leaves the old file whole and no temporary file behind, and still closes the figure.
    fig, _ = plt.subplots()
    fig.savefig = broken
    before = path.read_bytes()
    with pytest.raises(RuntimeError, match="disk on fire"):
        save_figure(fig, path)
    assert path.read_bytes() == before
    assert not plt.fignum_exists(fig.number)
    assert [p.name for p in path.parent.iterdir()] == ["line.png"]


@pytest.mark.parametrize("name, magic", [("m.pdf", b"%PDF"), ("m.SVG", b"<?xml"), ("m.png", b"\x89PNG"),
                                         ("m.jpg", b"\xff\xd8\xff")])
def test_save_figure_writes_the_format_its_suffix_names(tmp_path, name, magic):
    """Regression: every figure was written as PNG whatever its name (``f.pdf`` a PNG)."""
    import matplotlib.pyplot as plt

    from world_sim.record.figure import save_figure

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    save_figure(fig, tmp_path / name)
    assert (tmp_path / name).read_bytes()[:len(magic)] == magic


@pytest.mark.parametrize("name, message", [
    ("f.pdfx", r"f\.pdfx: matplotlib cannot write '\.pdfx' files \(use one of .*\.pdf, .*\.png, .*\.svg"),
    ("f", r"f: no file suffix to name the format \(use one of "),
])
def test_a_suffix_matplotlib_cannot_write_is_refused_and_nothing_is_written(tmp_path, name, message):
    import matplotlib.pyplot as plt

    from world_sim.record.figure import FIGURE_FORMATS, figure_format, save_figure

    with pytest.raises(ValueError, match=message):
        figure_format(name)
    fig, _ = plt.subplots()
    with pytest.raises(ValueError, match=message):  # the message after the directory part of the path
        save_figure(fig, tmp_path / name)
    assert list(tmp_path.iterdir()) == [] and not plt.fignum_exists(fig.number)
    assert {"png", "pdf", "svg"} <= set(FIGURE_FORMATS) and figure_format("a/b.PDF") == "pdf"


def test_pgf_is_refused_without_the_tex_program_that_draws_it(monkeypatch):
    import shutil

    from world_sim.record.figure import figure_format

    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(ValueError, match=r"^m\.pgf: matplotlib writes \.pgf with xelatex, which is not installed$"):
        figure_format("m.pgf")
    monkeypatch.setattr(shutil, "which", lambda name: f"/usr/bin/{name}")
    assert figure_format("m.pgf") == "pgf"
