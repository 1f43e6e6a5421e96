"""Tests of msgs_json.keys: the swarm key, loading it from a file or the environment, writing a key file."""

from __future__ import annotations

import json
import os
import stat

import pytest

from msgs_json.keys import AuthError, SwarmKey, generate_key, load_key, write_key

KEY = SwarmKey(bytes(range(32)))
OTHER = SwarmKey(bytes(range(1, 33)))


def test_generate_key_is_32_random_bytes_hex():
    a, b = generate_key(), generate_key()
    assert len(a) == 64 and len(bytes.fromhex(a)) == 32
    assert a != b
    assert SwarmKey.from_hex(a) == SwarmKey(bytes.fromhex(a))


def test_key_repr_does_not_reveal_the_secret():
    text = repr(KEY) + str(KEY)
    assert bytes(range(32)).hex() not in text
    assert KEY.fingerprint in text and len(KEY.fingerprint) == 8
    assert KEY != OTHER and KEY.fingerprint != OTHER.fingerprint


@pytest.mark.parametrize(("secret", "match"), [
    (b"short", r"^secret: must be 16 to 64 bytes, got 5$"),
    (bytes(65), r"secret: must be 16 to 64 bytes, got 65"),
    ("00" * 32, r"secret: must be bytes, got str"),
])
def test_key_length_and_type_are_checked(secret, match):
    with pytest.raises(AuthError, match=match):
        SwarmKey(secret)


def test_load_key_from_file_and_env(tmp_path, monkeypatch):
    hex_key = generate_key()
    path = tmp_path / "swarm.key"
    path.write_text(hex_key + "\n")
    monkeypatch.delenv("SWARMNAV_KEY", raising=False)
    assert load_key(path) == SwarmKey.from_hex(hex_key)
    assert load_key() is None
    monkeypatch.setenv("SWARMNAV_KEY", "")
    assert load_key() is None
    other = generate_key()
    monkeypatch.setenv("SWARMNAV_KEY", f"  {other.upper()}  ")
    assert load_key() == SwarmKey.from_hex(other)
    assert load_key(path) == SwarmKey.from_hex(hex_key)  # an explicit file wins over the env
    assert load_key(env=None) is None
    monkeypatch.setenv("MY_KEY", other)
    assert load_key(env="MY_KEY") == SwarmKey.from_hex(other)


@pytest.mark.parametrize(("content", "match"), [
    ("", r"is empty"),
    ("zz" * 32, r"expected hex digits, got non-hex content \(64 characters\)"),
    ("abc", r"expected an even number of hex digits, got 3"),
    ("ab" * 8 + " " + "ab" * 8, r"non-hex content"),
    ("ab" * 10, r"key must be 16 to 64 bytes, got 10"),
])
def test_bad_key_content_names_the_source_and_hides_it(tmp_path, monkeypatch, content, match):
    path = tmp_path / "bad.key"
    path.write_text(content)
    with pytest.raises(AuthError, match=rf"^key file {path}: .*{match}") as info:
        load_key(path)
    assert len(str(info.value).splitlines()) == 1
    if content:
        assert content not in str(info.value)
    monkeypatch.setenv("SWARMNAV_BAD", content or "   ")
    if content:
        with pytest.raises(AuthError, match=rf"^environment variable SWARMNAV_BAD: .*{match}"):
            load_key(env="SWARMNAV_BAD")


def test_unreadable_or_binary_key_file(tmp_path):
    with pytest.raises(AuthError, match=rf"^key file {tmp_path / 'missing'}: cannot read: No such file"):
        load_key(tmp_path / "missing")
    binary = tmp_path / "bin.key"
    binary.write_bytes(b"\xff\xfe" * 20)
    with pytest.raises(AuthError, match=r"non-ASCII content"):
        load_key(binary)


def test_write_key_is_0600_loadable_and_leaves_no_temp_files(tmp_path):
    path = tmp_path / "swarm.key"
    key = write_key(path)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert load_key(path) == key
    assert sorted(os.listdir(tmp_path)) == ["swarm.key"]
    with pytest.raises(FileExistsError, match=r"path: .* exists"):
        write_key(path)
    assert load_key(path) == key
    new = write_key(path, overwrite=True)
    assert new != key and load_key(path) == new
    assert sorted(os.listdir(tmp_path)) == ["swarm.key"]


def test_write_key_failure_keeps_the_old_key_and_cleans_up(tmp_path, monkeypatch):
    path = tmp_path / "swarm.key"
    key = write_key(path)

    def broken_replace(src, dst):
        raise OSError("disk gone")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk gone"):
        write_key(path, overwrite=True)
    assert load_key(path) == key
    assert sorted(os.listdir(tmp_path)) == ["swarm.key"]


# ---------------------------------------------------------------------------- least privilege: topic keys
from msgs_json.keys import TopicKeys, keys_for, load_swarm_key, node_topics, write_topic_keys  # noqa: E402
from msgs_json.wire import topic_key  # noqa: E402


@pytest.mark.parametrize(("label", "topics"), [
    ("sensor:7", ["sensors/s7/tx", "sensors/s7/rx", "sensors/s7/detect"]),
    ("sensor:0-1,5", [f"sensors/s{i}/{leaf}" for i in (0, 1, 5) for leaf in ("tx", "rx", "detect")]),
    ("navigator", ["robot/neighbours", "robot/cmd", "mission/status"]),
])
def test_node_topics_are_a_sensors_three_or_the_robots(label, topics):
    assert list(node_topics(label)) == topics


@pytest.mark.parametrize(("label", "match"), [
    ("sensor:", r"^for: expected sensor:<ids> \(e\.g\. sensor:7 or sensor:0-49\) or navigator, got 'sensor:'$"),
    ("world", r"got 'world'$"),
    ("sensor:a", r"got 'sensor:a'$"),
    ("sensor:9-3", r"^for: descending range '9-3' in 'sensor:9-3'$"),
])
def test_node_topics_refuses_other_labels(label, match):
    with pytest.raises(ValueError, match=match):
        node_topics(label)


def test_keys_for_derives_exactly_the_topic_keys_of_the_swarm_key():
    keys = keys_for(KEY, "sensor:3-4")
    assert keys.topics == tuple(sorted(node_topics("sensor:3-4")))
    for topic in keys.topics:
        assert SwarmKey(keys.topic_secret(topic)) == topic_key(KEY, topic)
        assert topic_key(keys, topic) == topic_key(KEY, topic)
    assert keys.fingerprint == KEY.fingerprint  # what the nodes' reports show: the one swarm key
    assert keys_for(OTHER, "sensor:3-4") != keys
    with pytest.raises(AuthError, match=r"^topic keys: holds no key for topic sensors/s5/tx \(it holds the keys of "
                                        r"sensor:3-4\)$"):
        keys.topic_secret("sensors/s5/tx")


def test_topic_keys_never_show_their_secrets():
    keys = keys_for(KEY, "navigator")
    text = repr(keys) + str(keys)
    assert all(keys.topic_secret(t).hex() not in text for t in keys.topics)
    assert "3 topics of navigator" in text and KEY.fingerprint in text


def test_topic_key_files_are_0600_atomic_and_load_back(tmp_path):
    path = tmp_path / "s7.key"
    keys = keys_for(KEY, "sensor:7")
    write_topic_keys(path, keys)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert sorted(os.listdir(tmp_path)) == ["s7.key"]
    loaded = load_key(path)
    assert isinstance(loaded, TopicKeys) and loaded == keys and loaded.label == "sensor:7"
    with pytest.raises(AuthError, match=rf"^key file {path}: holds no key for topic robot/cmd \(it holds the keys "
                                        r"of sensor:7\)$"):
        loaded.topic_secret("robot/cmd")
    with pytest.raises(FileExistsError, match=r"path: .* exists"):
        write_topic_keys(path, keys_for(OTHER, "sensor:7"))
    assert load_key(path) == keys


def test_load_swarm_key_refuses_a_file_of_topic_keys(tmp_path):
    path = tmp_path / "nav.key"
    write_topic_keys(path, keys_for(KEY, "navigator"))
    with pytest.raises(AuthError, match=rf"^key file {path}: holds the topic keys of navigator, not the swarm key$"):
        load_swarm_key(path)
    swarm = tmp_path / "swarm.key"
    written = write_key(swarm)
    assert load_swarm_key(swarm) == written


def _bad_topic_files():
    good = json.loads(keys_for(KEY, "sensor:1").to_text())
    k = good["keys"]
    return [
        (keys_for(KEY, "sensor:1").to_text()[:120], r"truncated or malformed topic keys \(not one JSON object\)"),
        (json.dumps({**good, "schema": "x/1"}), r"schema: expected 'swarmnav-topic-keys/1'$"),
        (json.dumps({**good, "extra": 1}), r"unexpected field 'extra' \(a topic-key file has schema, for, master and keys\)$"),
        (json.dumps({**good, "for": "sensor:2"}), r"keys: no key for topic sensors/s2/tx \(3 of the 3 topics of "
                                                  r"sensor:2 missing\)$"),
        (json.dumps({**good, "keys": {t: v for t, v in k.items() if not t.endswith("rx")}}),
         r"keys: no key for topic sensors/s1/rx \(1 of the 3 topics of sensor:1 missing\)$"),
        (json.dumps({**good, "keys": {**k, "robot/cmd": "00" * 32}}), r"keys: 'robot/cmd' is not a topic of sensor:1$"),
        (json.dumps({**good, "keys": {**k, "sensors/s1/tx": "zz" * 32}}),
         r"keys: the key of sensors/s1/tx: expected 64 lower-case hex digits$"),
        (json.dumps({**good, "keys": {**k, "sensors/s1/tx": k["sensors/s1/tx"][:40]}}),
         r"keys: the key of sensors/s1/tx: expected 64 lower-case hex digits$"),
        (json.dumps({**good, "master": 7}), r"master: expected the swarm key's fingerprint, 8 lower-case hex digits$"),
        (json.dumps({**good, "for": "everyone"}), r"for: expected sensor:<ids> .* got 'everyone'$"),
    ]


@pytest.mark.parametrize("case", range(10))
def test_a_bad_topic_key_file_is_one_line_naming_the_file_and_never_its_secrets(tmp_path, case):
    text, match = _bad_topic_files()[case]
    path = tmp_path / "bad.key"
    path.write_text(text)
    with pytest.raises(AuthError, match=rf"^key file {path}: {match}") as info:
        load_key(path)
    message = str(info.value)
    assert "\n" not in message
    assert all(keys_for(KEY, "sensor:1").topic_secret(t).hex()[:16] not in message
               for t in node_topics("sensor:1"))
