"""world_sim.scenarios: the named scenarios, ``--scenario paper`` the paper's own settings."""

import dataclasses
import tomllib
from pathlib import Path


from swarmnav.cli import main
from world_sim.scenarios import NAMES, scenario_path
from world_sim.sim.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_the_paper_scenario_pins_the_papers_surface_and_keeps_every_other_default_of_its_section_5():
    assert "paper" in NAMES
    paper = load_scenario(scenario_path("paper"))
    assert Scenario().rbf_smoothing == "auto" and paper.rbf_smoothing == 0.0
    differs = {f.name for f in dataclasses.fields(Scenario) if getattr(paper, f.name) != getattr(Scenario(), f.name)}
    assert differs == {"rbf_smoothing"}  # the defaults are the paper's §5 values but for the smoothing


def test_a_file_wins_over_a_name_and_a_path_like_text_is_never_a_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").write_text("n_sensors: 40\n")
    assert scenario_path("paper") == "paper" and load_scenario(scenario_path("paper")).n_sensors == 40
    assert scenario_path("paper.yaml") == "paper.yaml" and scenario_path("x/paper") == "x/paper"
    assert scenario_path(None) is None


def test_an_unknown_name_is_the_missing_files_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--scenario", "papers", "--quiet"]) == 2
    assert capsys.readouterr().err.startswith("swarmnav: error: --scenario papers: cannot read")


def test_swarmnav_run_of_the_paper_scenario_is_the_mission_at_smoothing_zero(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    common = ["--seed", "3", "--set", "n_sensors=60", "--set", "area_width=250", "--set", "area_height=250",
              "--set", "target=[200,180]", "--quiet"]
    for argv in (["run", "--scenario", "paper", *common, "--out", str(a)],
                 ["run", *common, "--set", "rbf_smoothing=0", "--out", str(b)]):
        try:
            main(argv)
        except SystemExit as exc:
            assert exc.code in (0, 1, None)
    assert a.read_text().split('"wall_s"')[0] == b.read_text().split('"wall_s"')[0]
    assert '"rbf_smoothing_chosen"' not in a.read_text()


def test_the_named_scenarios_are_installed_with_the_package():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "scenarios/*.yaml" in data["world_sim"]
