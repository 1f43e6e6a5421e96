"""The library's user errors: bad input a user gave (a scenario key, a bag, a port), raised as one line.

Every module of world_sim raises a subclass of :class:`InputError` for what a user got wrong; only the
command line (:mod:`swarmnav.cli`) turns it into ``swarmnav: error: <message>`` and exit status 2.
"""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input a user gave; the message is one line and names what is wrong."""
