"""msgs_json.overrides: which rules of a ROS command line give a parameter to a node, by name or by wildcard."""

import pytest

from msgs_json.overrides import Source, override_sources, ros_arguments


def test_ros_arguments_are_read_inside_ros_args_only():
    assert ros_arguments(["-p", "x:=1", "--ros-args", "-p", "a:=1", "--param", "b:=2", "-r", "__node:=n",
                          "--params-file", "f.yaml", "--", "-p", "c:=3"]) == [
        ("-p", "a:=1"), ("-p", "b:=2"), ("--params-file", "f.yaml")]


def test_sources_by_rcl_rules(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    shared: 1\n    both: 1\n"
                 "world_sim:\n  ros__parameters:\n    own: 1\n    nested:\n      deep: 2\n"
                 "/ns:\n  world_sim:\n    ros__parameters:\n      in_ns: 1\n"
                 "robot_navigator:\n  ros__parameters:\n    other: 1\n"
                 "/**/world_sim:\n  ros__parameters:\n    pattern: 1\n")
    args = ["--ros-args", "--params-file", str(f), "-p", "both:=2", "-p", "world_sim:mine:=1",
            "-p", "/world_sim:slashed:=1", "-p", "robot_navigator:theirs:=1", "-p", "/**:wild:=1"]
    got = override_sources(args, ["world_sim"])
    assert got == {
        "both": [Source(False, str(f), "/**"), Source(True)], "mine": [Source(True)], "slashed": [Source(True)],
        "wild": [Source(False, section="/**")], "shared": [Source(False, str(f), "/**")],
        "own": [Source(True, str(f), "world_sim")], "nested.deep": [Source(True, str(f), "world_sim")],
        "pattern": [Source(False, str(f), "/**/world_sim")]}
    assert override_sources(args, ["world_sim"], "/ns")["in_ns"] == [Source(True, str(f), "/ns/world_sim")]
    # A node addressed by two names (a sensor started as sensor_agent, named sensor_3).
    assert override_sources(["--ros-args", "-p", "sensor_agent:gossip:=x"], ["sensor_3", "sensor_agent"]) == {
        "gossip": [Source(True)]}
    assert Source(False, "s.yaml", "/**").describe() == "the /** section of s.yaml"
    assert Source(True).describe() == "-p"


@pytest.mark.parametrize("text", ["- 1\n", "a: [1,\n"])
def test_a_file_rcl_refused_adds_nothing(tmp_path, text):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    assert override_sources(["--ros-args", "--params-file", str(f), "--params-file", str(tmp_path / "no")],
                            ["n"]) == {}
