"""The replay rule and the future-epoch refusal, shared by :class:`msgs_json.auth.Verifier` and the wire.

:class:`ReplayState` is the one rule by which a signed message is a replay (kept per topic and signer
by :class:`msgs_json.wire.Wire`, per verifier by :class:`~msgs_json.auth.Verifier`);
:func:`future_epoch` refuses an authentic message from an epoch no honest sender has reached, before it
enters the replay state.

Nothing here imports rclpy.
"""

from __future__ import annotations

from typing import Any, Mapping

from .jsontext import MessageError

__all__ = ["FutureEpochError", "ReplayState", "future_epoch"]


class FutureEpochError(MessageError):
    """An authentic message from an epoch its receiver knows no honest sender has reached."""


def future_epoch(sid: str, epoch: int, payload: Mapping[str, Any], max_epoch: int | None) -> FutureEpochError | None:
    """The error for a message whose ``auth.epoch`` or payload ``epoch`` is beyond ``max_epoch``, else None."""
    claimed = max(epoch, payload.get("epoch", 0))
    if max_epoch is None or claimed <= max_epoch:
        return None
    return FutureEpochError(f"{sid}: epoch: {claimed} is beyond the newest possible, {max_epoch}")


class ReplayState:
    """The replay rule, per sender: the newest epoch accepted and the nonces seen within the window.

    Used by :class:`~msgs_json.auth.Verifier` and by every topic of :class:`msgs_json.wire.Wire`, so the rule is written
    once. A message is a replay if its epoch is below the newest accepted from its sender minus
    ``window``, or if its nonce was seen already. Nonces of older epochs are pruned now and then (the
    epoch rule rejects them anyway), so the memory per sender stays bounded.

    Parameters
    ----------
    window : int
        Epochs of slack, >= 0.
    """

    __slots__ = ("window", "_newest", "_nonces")

    def __init__(self, window: int) -> None:
        if isinstance(window, bool) or not isinstance(window, int) or window < 0:
            raise ValueError(f"window: must be an integer >= 0, got {window!r}")
        self.window = window
        self._newest: dict[str, int] = {}
        # sender -> nonce -> epoch
        self._nonces: dict[str, dict[str, int]] = {}

    def newest(self, sender: str) -> int | None:
        """The newest epoch accepted from ``sender``, None before the first."""
        return self._newest.get(sender)

    def remembered(self, sender: str) -> int:
        """How many of ``sender``'s nonces are kept."""
        return len(self._nonces.get(sender, ()))

    def admit(self, sender: str, epoch: int, nonce: str) -> str | None:
        """None, and the message is recorded, if it is no replay; else why: ``"epoch"`` or ``"nonce"``."""
        newest = self._newest.get(sender)
        if newest is not None and epoch < newest - self.window:
            return "epoch"
        seen = self._nonces.get(sender)
        if seen is None:
            seen = self._nonces[sender] = {}
        elif nonce in seen:
            return "nonce"
        seen[nonce] = epoch
        if newest is None or epoch > newest:
            self._newest[sender] = epoch
            floor = epoch - self.window
            if len(seen) > 4 * (self.window + 1):  # prune now and then, not on every message
                for old in [n for n, e in seen.items() if e < floor]:
                    del seen[old]
        return None
