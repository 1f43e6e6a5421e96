"""world_sim.live.layout: the shipped viewer layout is the generated one, and shows what the view serves."""

from __future__ import annotations

import tomllib
from pathlib import Path

from world_sim.live.foxglove import POINT_FIELDS, TOPICS
from world_sim.live.layout import LAYOUT_PATH, LOG, THREE_D, foxglove_layout, layout_text
from world_sim.sim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[3]


def test_shipped_layout_is_the_generated_one_and_installed():
    assert LAYOUT_PATH.read_text(encoding="utf-8") == layout_text(), \
        "regenerate it: python -m world_sim.live.layout"
    data_files = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["data-files"]
    assert str(LAYOUT_PATH.relative_to(ROOT)) in data_files["share/world_sim/config"]


def test_layout_has_what_the_importers_require():
    # Lichtblick's validateLayoutData: configById and globalVariables objects, playbackConfig.speed a number,
    # layout a mosaic of panel ids present in configById.
    layout = foxglove_layout()
    assert isinstance(layout["configById"], dict) and isinstance(layout["globalVariables"], dict)
    assert isinstance(layout["playbackConfig"]["speed"], float)
    mosaic = layout["layout"]
    assert {mosaic["first"], mosaic["second"]} == set(layout["configById"]) == {THREE_D, LOG}


def test_layout_shows_every_served_topic():
    cfg = foxglove_layout()["configById"]
    three_d = cfg[THREE_D]
    # /tf is drawn as the frames, /mission/status in the Log panel; the rest in the 3D panel.
    assert set(three_d["topics"]) == set(TOPICS) - {"/tf", "/mission/status"}
    assert cfg[LOG]["topicToRender"] == "/mission/status"
    swarm = three_d["topics"]["/world/swarm"]
    assert swarm["colorField"] == "belief" and "belief" in POINT_FIELDS
    assert swarm["colorMode"] == "colormap" and (swarm["minValue"], swarm["maxValue"]) == (0.0, 1.0)
    assert three_d["fixedFrame"] == "world" and three_d["followTf"] == "world"


def test_layout_frames_the_scenarios_area():
    cam = foxglove_layout(Scenario(area_width=800, area_height=300))["configById"][THREE_D]["cameraState"]
    assert cam["targetOffset"] == [400.0, 150.0, 0.0] and cam["perspective"] is False
