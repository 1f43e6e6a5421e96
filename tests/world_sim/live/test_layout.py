"""world_sim.live.layout: the shipped viewer layout is the generated one, and shows what the view serves."""

from __future__ import annotations

import tomllib
from pathlib import Path

from world_sim.live.foxglove import POINT_FIELDS, TOPICS
import pytest

from world_sim.live.layout import LOG, ROS_OUT, THREE_D, VIEWERS, foxglove_layout, layout_path, layout_text
from world_sim.sim.scenario import Scenario

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("viewer", VIEWERS)
def test_shipped_layout_is_the_generated_one_and_installed(viewer):
    path = layout_path(viewer)
    assert path.read_text(encoding="utf-8") == layout_text(viewer=viewer), \
        "regenerate it: python -m world_sim.live.layout"
    data_files = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["data-files"]
    assert str(path.relative_to(ROOT)) in data_files["share/world_sim/config"]


def test_each_viewer_gets_its_own_log_panel_type_and_the_rest_is_the_same():
    fox, lb = foxglove_layout(viewer="foxglove"), foxglove_layout(viewer="lichtblick")
    assert fox["layout"]["second"] == LOG and lb["layout"]["second"] == ROS_OUT
    assert fox["configById"][LOG] == lb["configById"][ROS_OUT]
    assert fox["configById"][THREE_D] == lb["configById"][THREE_D]
    with pytest.raises(ValueError, match=r"^viewer: expected one of foxglove, lichtblick, got 'rviz'$"):
        foxglove_layout(viewer="rviz")
    with pytest.raises(ValueError, match=r"^viewer: expected one of foxglove, lichtblick, got 'rviz'$"):
        layout_path("rviz")


def test_no_line_is_drawn_from_a_frame_to_its_parent():
    # Else the viewer draws odom -> base_link as a line from the origin to the robot.
    assert foxglove_layout()["configById"][THREE_D]["scene"]["transforms"]["lineWidth"] == 0.0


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
