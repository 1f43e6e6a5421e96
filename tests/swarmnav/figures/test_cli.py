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
    assert (args.out, args.quick, args.only, args.overrides) == ("docs/figures", True, ["fig8_theta"],
                                                                   ["theta=0.1"])
    with pytest.raises(SystemExit) as info:  # --only takes the figures' names only: a usage error
        build_parser().parse_args(["figures", "--only", "fig3"])
    assert info.value.code == 2

