"""The figures drawn once for the whole package of tests: ``swarmnav figures --quick`` on a lighter mission."""

import json

import pytest

from tests.swarmnav.figures.cases import REDUCED
from swarmnav.cli import main


@pytest.fixture(scope="package")
def drawn(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    data = out / "data.json"
    argv = ["figures", "--quick", "--seed", "3", "--out", str(out), "--data", str(data)]
    for item in REDUCED:
        argv += ["--set", item]
    assert main(argv) == 0
    return out, json.loads(data.read_text())
