"""The shipped viewer layouts (``resource/world_sim/config/{foxglove,lichtblick}_layout.json``), from the SDK's types.

A 3D panel (top-down, frame ``world``) with the swarm coloured by belief, the robot's pose, the plan as a
line, the waypoints, the scene (area, target and its ε circle, obstacles, the trail) and the frames (axes
and labels; no line from a frame to its parent: it would draw the robot's ``odom -> base_link`` as a
line from the origin), beside a log panel of ``/mission/status``. One file per viewer because the log
panel's type differs: ``Log`` in Foxglove, ``RosOut`` in Lichtblick (whose own panel list has no ``Log``:
"Unknown panel type"); everything else is the same. Each panel's configuration is built with ``foxglove.layouts`` (the SDK's
typed panel settings); the file around them is the layout JSON that the apps' "Import from file…" reads
(``configById``, ``globalVariables``, ``userNodes``, ``playbackConfig``, ``layout``): the SDK's own
``Layout.to_json`` writes a newer shape that Lichtblick's importer (``validateLayoutData``) refuses.

``python -m world_sim.live.layout [DIR]`` writes both (default: the folder in the source tree); a test checks
that the shipped files are what this module makes.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import foxglove.layouts as fl

from world_sim.sim.scenario import Scenario

__all__ = ["foxglove_layout", "layout_text", "LAYOUT_DIR", "LAYOUT_PATH", "VIEWERS", "THREE_D", "LOG", "ROS_OUT",
           "layout_path"]

#: Where the layouts live in the source tree (installed under share/world_sim/config).
LAYOUT_DIR = Path(__file__).resolve().parents[2] / "resource" / "world_sim" / "config"
THREE_D, LOG, ROS_OUT = "3D!swarmnav", "Log!swarmnav", "RosOut!swarmnav"
#: viewer -> the id of its log panel (the panel type before the ``!``).
VIEWERS = {"foxglove": LOG, "lichtblick": ROS_OUT}


def layout_path(viewer: str = "foxglove", folder: Path = LAYOUT_DIR) -> Path:
    """``folder/<viewer>_layout.json``."""
    if viewer not in VIEWERS:
        raise ValueError(f"viewer: expected one of {', '.join(VIEWERS)}, got {viewer!r}")
    return Path(folder) / f"{viewer}_layout.json"


#: The Foxglove layout (the file earlier versions shipped alone).
LAYOUT_PATH = layout_path("foxglove")


def _config(model: Any) -> dict[str, Any]:
    """A panel's configuration as the SDK serialises it (unset settings left out)."""
    return json.loads(model.to_json())


def foxglove_layout(scenario: Scenario | None = None, viewer: str = "foxglove") -> dict[str, Any]:
    """``viewer``'s layout (foxglove or lichtblick) as a JSON-ready dict, framed on ``scenario``'s area
    (default: the paper's)."""
    log_id = VIEWERS.get(viewer)
    if log_id is None:
        raise ValueError(f"viewer: expected one of {', '.join(VIEWERS)}, got {viewer!r}")
    s = Scenario() if scenario is None else scenario
    w, h = float(s.area_width), float(s.area_height)
    three_d = fl.ThreeDeeConfig(
        follow_tf="world", fixed_frame="world", follow_mode="follow-none",
        camera_state=fl.ThreeDeeCameraState(perspective=False, distance=1.5 * max(w, h), phi=0.0, theta_offset=0.0,
                                            target_offset=(w / 2, h / 2, 0.0)),
        layers={"grid": fl.BaseRendererGridLayerSettings(frame_id="world", size=max(w, h), divisions=10,
                                                         position=(w / 2, h / 2, 0.0), color="#d0d0d080")},
        topics={
            "/world/swarm": fl.BaseRendererPointCloudTopicSettings(
                visible=True, point_size=6.0, color_mode="colormap", color_field="belief", color_map="turbo",
                min_value=0.0, max_value=1.0),
            "/world/robot_pose": fl.BaseRendererPoseTopicSettings(visible=True, type="arrow",
                                                                  arrow_scale=(12.0, 3.0, 3.0), color="#000000"),
            "/robot/plan": fl.BaseRendererPosesTopicSettings(visible=True, type="line", line_width=1.5,
                                                             gradient=("#1f77b4ff", "#1f77b4ff")),
            "/robot/waypoints": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            "/world/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
        },
        scene=fl.BaseRendererSceneSettings(transforms=fl.BaseRendererTransforms(show_label=True, axis_size=10.0,
                                                                                  line_width=0.0)),
    )
    log = fl.LogConfig(topic_to_render="/mission/status", show_level=True, show_name=True)
    return {
        "configById": {THREE_D: _config(three_d), log_id: _config(log)},
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {"first": THREE_D, "second": log_id, "direction": "row", "splitPercentage": 72},
    }


def layout_text(scenario: Scenario | None = None, viewer: str = "foxglove") -> str:
    """The layout file's text (indented JSON, newline at the end)."""
    return json.dumps(foxglove_layout(scenario, viewer), indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    folder = Path(argv[0]) if argv else LAYOUT_DIR
    folder.mkdir(parents=True, exist_ok=True)
    for viewer in VIEWERS:
        path = layout_path(viewer, folder)
        path.write_text(layout_text(viewer=viewer), encoding="utf-8")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
