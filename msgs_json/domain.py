"""The ROS domain a process was given in its environment: ``$ROS_DOMAIN_ID``, read as rcl reads it.

One rule for every program that takes its domain from there (the launcher, ``swarmnav worker``, a radio
relay): an empty or unset variable is no domain, anything but an integer in [0, 232] is one line naming it.
"""

from __future__ import annotations

import os
from typing import Mapping

__all__ = ["DOMAIN_ENV", "domain_from_env"]

#: The variable rcl reads the domain from.
DOMAIN_ENV = "ROS_DOMAIN_ID"


def domain_from_env(env: Mapping[str, str] | None = None) -> int | None:
    """``$ROS_DOMAIN_ID`` of ``env`` (default: this process's environment), or None if unset or empty.

    Raises
    ------
    ValueError
        Not an integer in [0, 232] (one line naming ROS_DOMAIN_ID).
    """
    env = os.environ if env is None else env
    text = env.get(DOMAIN_ENV, "").strip()
    if not text:
        return None  # rcl too takes an empty ROS_DOMAIN_ID for unset
    try:
        value = int(text, 10)
    except ValueError:
        value = None
    if value is None or not 0 <= value <= 232:
        raise ValueError(f"{DOMAIN_ENV}: must be an integer in [0, 232], got {env[DOMAIN_ENV]!r}")
    return value
