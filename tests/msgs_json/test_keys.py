"""Tests of msgs_json.keys: the swarm key, loading it from a file or the environment, writing a key file."""

from __future__ import annotations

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
