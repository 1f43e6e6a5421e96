"""Sensor hosts started by hand: what the world announces of its mission and whether a host agrees with it.

With ``swarmnav launch --workers remote`` the sensors run in ``swarmnav worker`` processes that someone starts
on other machines, each with its own copy of the scenario (a params file, or the same ``--scenario/--set``)
and of the key. A host that got either wrong would gossip with another ``theta`` or ``d_bar``, or sign with a
key the world rejects, and the mission would fail slowly or quietly differ from ``swarmnav run``. So the world
node publishes, latched, a ``config/1`` message on ``world/config`` (:func:`config_payload`): a digest of its
resolved scenario (``d_bar`` included), its size, seed and ``d_bar`` in clear for the message, and the key's
fingerprint (8 hex of SHA-256; never the key). A worker computes the same from its own scenario and key and
starts no sensor unless they agree (:func:`refusal` gives the one-line reason). The message is not signed: a
forged one can at worst make a worker refuse or start, and a started worker's sensors still accept only
messages signed with the right key; the world also refuses a hello with another ``d_bar`` on its own.

Nothing here imports rclpy.
"""

from __future__ import annotations

import hashlib
from typing import Any, Mapping, Sequence

from msgs_json.jsontext import canonical_json

__all__ = ["scenario_digest", "config_payload", "refusal"]


def scenario_digest(scenario_dict: Mapping[str, Any]) -> str:
    """SHA-256 (64 hex) of the canonical JSON of a resolved scenario's ``to_dict()``."""
    if not isinstance(scenario_dict, Mapping):
        raise ValueError(f"scenario_dict: expected a mapping, got {type(scenario_dict).__name__}")
    return hashlib.sha256(canonical_json(dict(scenario_dict)).encode("ascii")).hexdigest()


def config_payload(scenario_dict: Mapping[str, Any], key_fingerprint: str | None, *,
                   detect_in_rx: bool = False) -> dict[str, Any]:
    """The ``config/1`` payload of a mission: digest, ``n_sensors``, ``d_bar``, ``seed`` and the key fingerprint.

    Parameters
    ----------
    scenario_dict : mapping
        The resolved scenario (``Scenario.to_dict()`` after ``setup_mission``: ``d_bar`` >= 1).
    key_fingerprint : str, optional
        ``SwarmKey.fingerprint``; None for an unsigned mission.
    detect_in_rx : bool
        The world sends each detection inside the rx (launch's default): ``"detect_in_rx": true``
        tells a worker to make no detect readers. Absent when false, so a world without it announces
        what it always did.
    """
    if not isinstance(detect_in_rx, bool):
        raise ValueError(f"detect_in_rx: expected a bool, got {detect_in_rx!r}")
    d_bar = scenario_dict.get("d_bar") if isinstance(scenario_dict, Mapping) else None
    if not isinstance(d_bar, int) or d_bar < 1:
        raise ValueError(f"scenario_dict: d_bar must be resolved (an integer >= 1), got {d_bar!r}")
    return {"digest": scenario_digest(scenario_dict), "n_sensors": int(scenario_dict["n_sensors"]),
            "d_bar": d_bar, "seed": int(scenario_dict["seed"]), "key_fingerprint": key_fingerprint,
            **({"detect_in_rx": True} if detect_in_rx else {})}


def refusal(mine: Mapping[str, Any], world: Mapping[str, Any], ids: Sequence[int]) -> str | None:
    """Why a worker hosting ``ids`` with config ``mine`` must not join the world's ``world``; None if it may.

    The checks go from the most specific cause to the least: ids beyond the world's sensors, ``d_bar``, the
    key (signed or not, then which), the seed, and last the rest of the scenario (the digest).
    """
    n = int(world["n_sensors"])
    beyond = [int(i) for i in ids if not 0 <= int(i) < n]
    if beyond:
        return f"sensor ids {beyond[0]}..{beyond[-1]} are beyond the world's {n} sensors (ids 0-{n - 1})"
    if mine["d_bar"] != world["d_bar"]:
        return (f"d_bar {mine['d_bar']} disagrees with the world's {world['d_bar']} "
                f"(give this worker the world's scenario, or --set d_bar={world['d_bar']})")
    yours, theirs = mine["key_fingerprint"], world["key_fingerprint"]
    if (yours is None) != (theirs is None):
        return ("the world signs its messages and this worker has no key (--key FILE: the launch's key file)"
                if yours is None else "the world runs unsigned and this worker has a key (--no-auth)")
    if yours != theirs:
        return f"key {yours} disagrees with the world's {theirs} (--key FILE: the launch's key file)"
    if mine["seed"] != world["seed"]:
        return f"seed {mine['seed']} disagrees with the world's {world['seed']} (--seed {world['seed']})"
    if mine["n_sensors"] != n:
        return f"n_sensors {mine['n_sensors']} disagrees with the world's {n} (--set n_sensors={n})"
    if mine["digest"] != world["digest"]:
        return (f"scenario {mine['digest'][:12]} disagrees with the world's {world['digest'][:12]} "
                "(give this worker the same --scenario/--set or --params file as the launch)")
    return None
