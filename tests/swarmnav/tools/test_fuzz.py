"""``python -m swarmnav.tools.fuzz`` at a small count: every subscriber kind, plain, signed and structured."""

import json

import pytest

from swarmnav.tools.fuzz import KINDS, PATHS, main, run_fuzz

# Real node objects on a private rclpy Context (the callbacks are driven directly).
pytestmark = pytest.mark.ros


def test_every_kind_and_path_has_no_crash_no_forgery_and_rejects_most():
    results = run_fuzz(cases=200)
    assert list(results) == list(KINDS)
    for kind, paths in results.items():
        assert list(paths) == list(PATHS), kind
        for path, r in paths.items():
            where = f"{kind} {path}: {r['examples']}"
            assert r["cases"] == 200, where
            assert r["crashes"] == r["accepted_forgeries"] == r["accepted_invalid"] == r["fast_not_unchanged"] == 0, where
            # Most cases are rejected with a reason; what the wire accepts is authentic (or plain) and valid.
            assert sum(r["rejected"].values()) > 100 and r["accepted"] < 100, where
            assert sum(v["cases"] for v in r["by_label"].values()) == 200, where
            assert (r["genuine"] == 0) == (path == "plain"), where
        # Genuinely signed garbage of stale epochs is accepted by the wire and then ignored by the node.
        assert paths["signed"]["accepted"] > 0 or kind == "cmd", kind
        kept = paths["structured"]["by_label"]["text:kept-mac"]
        assert kept["accepted"] <= kept["genuine"], kind
    assert results["rx"]["signed"]["rejected"]["rx:forged"] > 0
    assert results["tx"]["plain"]["ignored"]["tx:repeat"] > 0


def test_the_command_prints_json_and_a_table(capfd):
    # capfd, not capsys: the EventsExecutor enables faulthandler, which needs a real stderr.
    assert main(["--cases", "20", "--kinds", "detect", "--signed", "yes", "--json"]) == 0
    out = json.loads(capfd.readouterr().out)
    assert list(out) == ["detect"] and list(out["detect"]) == ["signed", "structured"]
    assert main(["--cases", "20", "--kinds", "detect", "--signed", "no"]) == 0
    table = capfd.readouterr().out.splitlines()
    assert table[0].split()[:5] == ["kind", "path", "cases", "crashes", "forgeries"]
    assert table[1].split()[:5] == ["detect", "plain", "20", "0", "0"]
    assert main(["--cases", "0"]) == 2
    assert "fuzz: cases: expected an integer >= 1, got 0" in capfd.readouterr().err
