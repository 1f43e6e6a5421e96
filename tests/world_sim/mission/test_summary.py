"""results.json assembled whole: the mission's fields, then the blocks of whoever carried it."""

import json

from world_sim.mission.summary import RESULT_BLOCKS, results_document


def test_the_blocks_follow_the_mission_in_their_order_whatever_order_they_come_in():
    mission = {"success": True, "reason": "reached", "epochs": 3, "scenario": {"seed": 1}}
    doc = results_document(mission, launch={"processes": 2}, security={"world": {"ok": 1}},
                           transport={"kind": "ros2"})
    assert list(doc) == [*mission, *RESULT_BLOCKS]
    assert doc["transport"] == {"kind": "ros2"} and doc["launch"] == {"processes": 2}
    assert list(mission) == ["success", "reason", "epochs", "scenario"]  # not changed


def test_a_block_given_again_keeps_its_place_and_takes_the_new_content():
    node = results_document({"success": False, "implausible_rejected": None}, transport={"kind": "ros2"},
                            security={"world": {"rejected": 0}})
    later = results_document({**node, "implausible_rejected": 4},
                             security={**node["security"], "navigator": {"rejected": 1}}, launch={"domain_id": 7})
    assert list(later) == ["success", "implausible_rejected", "transport", "security", "launch"]
    assert later["security"] == {"world": {"rejected": 0}, "navigator": {"rejected": 1}}
    assert later["implausible_rejected"] == 4 and node["implausible_rejected"] is None
    assert "launch" not in node


def test_without_blocks_it_is_the_mission_alone():
    mission = {"success": True, "epochs": 1}
    doc = results_document(mission)
    assert doc == mission and doc is not mission
    assert json.dumps(doc) == json.dumps(mission)
