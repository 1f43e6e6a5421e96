"""swarmnav figures on the command line: every PNG written (atomically), the options parsed."""

import pytest

from swarmnav.cli import build_parser
from swarmnav.figures.analyses import FIGURES

PNG = b"\x89PNG\r\n\x1a\n"


def test_every_figure_is_a_png(drawn):
    out, _ = drawn
    for name in FIGURES:
        blob = (out / f"{name}.png").read_bytes()
        assert blob[:8] == PNG, name
        assert len(blob) > 20_000, name  # a drawn figure, not an empty canvas
    assert not list(out.glob(".*.png")), "temporary files left behind"


def test_cli_adds_the_figure_options():
    args = build_parser().parse_args(["figures", "--quick", "--only", "fig8_theta", "--set", "theta=0.1"])
    assert (args.out, args.quick, args.only, args.overrides) == ("figures", True, ["fig8_theta"],
                                                                   ["theta=0.1"])
    # Several names after one --only, and --only again: all of them, in order.
    args = build_parser().parse_args(["figures", "--only", "fig8_theta", "fig6_rrt", "--only", "fig2_voronoi"])
    assert args.only == ["fig8_theta", "fig6_rrt", "fig2_voronoi"]
    with pytest.raises(SystemExit) as info:  # --only takes the figures' names only: a usage error
        build_parser().parse_args(["figures", "--only", "fig3"])
    assert info.value.code == 2



@pytest.mark.parametrize("only, said", [(["fig8_theta"], "wrote 1 figure to "),
                                        (["fig8_theta", "fig6_rrt"], "wrote 2 figures to ")])
def test_the_count_of_figures_written_is_in_words(only, said, tmp_path, monkeypatch, capsys):
    from swarmnav.figures import analyses, cli

    monkeypatch.setattr(analyses, "make_figures", lambda *a, **k: {"timings": {}})  # run_figures imports it when run
    args = build_parser().parse_args(["figures", "--out", str(tmp_path / "f"), "--only", *only])
    assert cli.run_figures(args) == 0
    assert capsys.readouterr().out.startswith(said + str(tmp_path / "f"))
