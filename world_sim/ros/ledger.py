"""What the world heard from each sensor over ROS: the rules of an epoch's tx, without rclpy.

The world node keeps one :class:`TxLedger`: each sensor's newest belief and its epoch, who answered the
open epoch, and what came too early, too late or twice. From it the node builds the next epoch's rx
bodies (a belief missed in its epoch is left out with ``missing_tx="drop"``, or its last value is
delivered with ``"last"``) and decides when a lockstep epoch may close: when every live sensor answered.
A hello that says another ``d_bar`` than the world's is refused, with the reason kept for the discovery
timeout. A sensor id whose hellos come in turn from two processes (the hello's ``host``), or that answers an epoch
twice unasked after its hellos moved to another process (or while two publishers are on its tx topic, which
the node asks DDS), is hosted twice: :attr:`TxLedger.hosted_twice` says so, and the world ends the mission
with it. Supervision: a sensor that has not answered for ``dead_after`` is silent; in lockstep, only while
the open epoch has also had no answer from anyone for that long (:meth:`TxLedger.silent`). With several targets a belief is a row of K values (target 0 first) and the bodies carry them all.
"""

from __future__ import annotations

from collections import Counter
from typing import Callable

import numpy as np

from msgs_json.wire import detect_body, rx_body, rx_item
from world_sim.sim.world import Epoch

__all__ = ["TxLedger"]


class TxLedger:
    """Per-sensor tx bookkeeping of the world node.

    Parameters
    ----------
    n : int
        Number of sensors.
    missing_tx : {"drop", "last"}
        A tx that missed its epoch: leave the sender out of the next rx, or deliver its last belief.
    channels : int
        K, beliefs per sensor (one per target); ``known`` has shape (N,) for one, (N, K) for more.
    detect_in_rx : bool
        :meth:`open` puts each sensor's detection into its rx body (and gives no detect body).
    """

    def __init__(self, n: int, *, missing_tx: str = "drop", channels: int = 1, detect_in_rx: bool = False) -> None:
        if missing_tx not in ("drop", "last"):
            raise ValueError(f"missing_tx: must be 'drop' or 'last', got {missing_tx!r}")
        self.n = n
        self.missing_tx = missing_tx
        self.channels = int(channels)
        self.detect_in_rx = bool(detect_in_rx)
        self.known = np.zeros(n if channels == 1 else (n, channels))  # last belief heard from each sensor (nu_0 = 0)
        self.known_epoch = np.full(n, -1, dtype=np.int64)
        self._late_epoch = np.full(n, -1, dtype=np.int64)
        self.fresh = np.zeros(n, dtype=bool)  # tx of the last closed epoch arrived in time
        self.seen0 = np.zeros(n, dtype=bool)  # epoch-0 hello heard during discovery
        self.replied = np.zeros(n, dtype=bool)
        self.n_replied = 0
        self.n_live = n
        self.heard_at = np.zeros(n)  # clock time of each sensor's last authentic tx
        #: Clock time of the open epoch's latest progress: its publishing's end, or its latest answer.
        self.progress_at = 0.0
        #: The epoch whose tx are awaited, or None between epochs.
        self.open_k: int | None = None
        #: Authentic, well-formed tx that came too late or too early to matter, by kind.
        self.ignored: Counter[str] = Counter()
        self.late_tx = 0  # tx that arrived after their epoch was closed (non-lockstep)
        self.missed_tx = 0  # sensor-epochs closed without that sensor's tx
        #: Why each refused sensor's latest hello was refused (a d_bar other than the world's).
        self.refused: dict[int, str] = {}
        #: The first sensor found hosted by two processes at once, as a one-line reason; None so far.
        self.hosted_twice: str | None = None
        self._hosts: dict[int, tuple[str | None, str]] = {}  # id -> (the host before, the latest host)
        self._resent_epoch = np.full(n, -1, dtype=np.int64)  # the latest epoch re-sent to each sensor
        #: The sensor whose tx just received answered its latest epoch again, unasked (else None): the
        #: node then asks DDS how many publish its tx (:meth:`two_publishers`).
        self.repeated: int | None = None

    def hello(self, i: int, value: float, *, discovering: bool, d_bar: int | None = None,
              world_d_bar: int | None = None, log: Callable[[str], None] | None = None,
              host: str | None = None) -> None:
        """Sensor ``i``'s epoch-0 tx: its nu_0 (0, or an insider's claim) while discovering, else ignored.

        A hello whose ``d_bar`` (the sensor's degree bound, when it says one) is not ``world_d_bar`` is
        refused: sensor ``i`` stays undiscovered, and the reason goes to ``log`` once (hellos repeat every
        half second) and into :attr:`refused`. An agreeing hello (a sensor started again right) clears it.
        ``host`` (the process the hello says it comes from) goes to :meth:`_note_host`.
        """
        if host is not None:
            self._note_host(i, host)
        if d_bar is not None and world_d_bar is not None and d_bar != world_d_bar:
            reason = (f"sensor {i}: d_bar {d_bar} disagrees with the world's {world_d_bar} "
                      f"(run it with -p d_bar:={world_d_bar})")
            if self.refused.get(i) != reason and log is not None:
                log(reason)
            self.refused[i] = reason
            self.ignored["tx:d_bar"] += 1
            return
        self.refused.pop(i, None)
        if discovering:
            self.seen0[i] = True
            self.known[i] = value
        else:
            self.ignored["tx:hello"] += 1

    def _note_host(self, i: int, host: str) -> None:
        """Sensor ``i`` said hello from ``host``; back to the host it had before the latest: hosted twice.

        A sensor restarted elsewhere moves once (A, then B for good); two live processes hosting one id both
        re-send their hellos until the world answers, so theirs alternate (A, B, A). Only the return to a
        host already left behind counts: one move is a restart, and a hello still in flight from a process
        that is gone cannot come after its successor's first.
        """
        before, latest = self._hosts.get(i, (None, host))
        if host == latest:
            self._hosts[i] = (before, latest)
            return
        if host == before and self.hosted_twice is None:
            self.hosted_twice = (f"sensor {i} is hosted twice: its hellos come in turn from {before} and {latest} "
                                 "(start each sensor id on one worker only)")
        self._hosts[i] = (latest, host)

    def _note_repeat(self, i: int, epoch: int) -> None:
        """Sensor ``i`` answered ``epoch`` again: after a move of its hellos, and unasked, it is hosted twice.

        A sensor answers an epoch once, and again only when the world re-sends it (:meth:`resent`). One whose
        hellos moved (a restart, or a second process whose hellos did not alternate with the first's because
        the mission began first) and that answers an epoch twice unasked has two processes answering.
        """
        if epoch != self.known_epoch[i] or self._resent_epoch[i] == epoch or self.hosted_twice is not None:
            return
        before, latest = self._hosts.get(i, (None, None))
        if before is None:
            # A second process whose hellos the world never heard (its writer matched only after the
            # world's first message had reached it and ended its hellos): the node asks DDS.
            self.repeated = i
            return
        self.hosted_twice = (f"sensor {i} is hosted twice: it answered epoch {epoch} twice, unasked, after its "
                             f"hellos moved from {before} to {latest} (start each sensor id on one worker only)")

    def two_publishers(self, i: int, count: int) -> None:
        """Sensor ``i``, which just answered its latest epoch again unasked, has ``count`` publishers of tx."""
        if count > 1 and self.hosted_twice is None:
            self.hosted_twice = (f"sensor {i} is hosted twice: it answered epoch {self.known_epoch[i]} twice, "
                                 f"unasked, and {count} publishers are on its tx topic (start each sensor id on "
                                 "one worker only)")

    def resent(self, ids: np.ndarray, epoch: int) -> None:
        """The world re-sent ``epoch`` to sensors ``ids``: their answering it again is no sign of a twin."""
        self._resent_epoch[ids] = epoch

    def discovery_timeout(self, missing: np.ndarray, timeout: float) -> str:
        """The mission's end reason when sensors ``missing`` were not discovered within ``timeout`` s."""
        shown = ", ".join(str(i) for i in missing[:10]) + (", ..." if missing.size > 10 else "")
        reason = f"discovery timeout: {missing.size} of {self.n} sensors not heard after {timeout:g} s (ids {shown})"
        unheard = set(missing.tolist())
        refused = [self.refused[i] for i in sorted(self.refused) if i in unheard]
        if refused:
            more = f" (and {len(refused) - 3} more refused)" if len(refused) > 3 else ""
            reason += "; " + "; ".join(refused[:3]) + more
        return reason

    def start(self, now: float) -> None:
        """The mission starts: every hello counts as the tx of epoch 0."""
        self.heard_at[:] = now
        self.fresh[:] = True
        self.known_epoch[:] = 0

    def receive(self, i: int, epoch: int, value: float, *, world_epoch: int, dead: bool, now: float) -> bool:
        """Sensor ``i``'s tx of ``epoch`` >= 1; True when it was the last live answer the open epoch awaited."""
        self.repeated = None
        if epoch <= self.known_epoch[i]:
            self.ignored["tx:repeat"] += 1
            self._note_repeat(i, epoch)
            return False
        if epoch > world_epoch:
            self.ignored["tx:future"] += 1  # no such epoch was sent: whoever signed it is confused
            return False
        if dead:
            self.ignored["tx:dead"] += 1
            return False
        self.heard_at[i] = now
        if epoch == self.open_k:
            self.progress_at = now
            if not self.replied[i]:
                self.replied[i] = True
                self.n_replied += 1
            self.known[i] = value
            self.known_epoch[i] = epoch
            return self.n_replied == self.n_live
        if epoch > self._late_epoch[i]:  # its epoch closed without it; not a repeat of a late one
            self._late_epoch[i] = epoch
            self.late_tx += 1
            if self.missing_tx == "last":  # then it still is i's newest belief
                self.known[i] = value
                self.known_epoch[i] = epoch
        return False

    def open(self, e: Epoch) -> list[tuple[str, str]]:
        """Await the tx of epoch ``e``; return each sensor's canonical (rx, detect) bodies for it.

        With ``detect_in_rx`` the rx body carries the detection and the detect body is "" (nothing to send).
        """
        k, links = e.index, e.links
        use_fresh = self.missing_tx == "drop"
        fresh, detected = self.fresh.tolist(), e.detected.tolist()
        indptr, indices = links.indptr.tolist(), links.indices.tolist()
        # Each belief goes into every neighbour's rx: format it once (canonical JSON, see sensor_agent.wire).
        if self.channels == 1:
            items = [rx_item(j, b) for j, b in enumerate(self.known.tolist())]
            chis = [(d, None) for d in detected]
        else:
            items = [rx_item(j, b[0], b[1:]) for j, b in enumerate(self.known.tolist())]
            chis = [(d[0], d[1:]) for d in detected]
        if self.detect_in_rx:
            def bodies_of(i: int, row: list[str]) -> tuple[str, str]:
                return rx_body(k, row, *chis[i]), ""
        else:
            det = (detect_body(k, False), detect_body(k, True))
            detects = [det[d] for d in detected] if self.channels == 1 else [detect_body(k, *c) for c in chis]

            def bodies_of(i: int, row: list[str]) -> tuple[str, str]:
                return rx_body(k, row), detects[i]
        bodies = []
        for i in range(self.n):
            row = indices[indptr[i]:indptr[i + 1]]
            bodies.append(bodies_of(i, [items[j] for j in row if not use_fresh or fresh[j]]))
        self.replied[:] = False
        self.n_replied = 0
        self.open_k = k
        return bodies

    def sent(self, epoch: int, now: float) -> None:
        """Epoch ``epoch``'s rx and detect were all published at ``now``: from then on answers can come."""
        if epoch == self.open_k:
            self.progress_at = now

    def quiet(self, now: float) -> float:
        """Seconds the open epoch has gone without progress (see :attr:`progress_at`)."""
        return now - self.progress_at

    def close(self) -> np.ndarray:
        """Close the open epoch: the beliefs the world holds now, shape (N,) (a copy)."""
        self.open_k = None
        self.missed_tx += int(self.n_live - self.n_replied)  # the dead are not expected to answer
        self.fresh[:] = self.replied
        return self.known.copy()

    def mark_dead(self, new: np.ndarray, dead: np.ndarray) -> bool:
        """Sensors ``new`` died (``dead`` is the mask of all); True when the open epoch awaits nobody now."""
        self.n_live = int(self.n - np.count_nonzero(dead))
        self.replied[new] = False
        self.n_replied = int(np.count_nonzero(self.replied & ~dead))
        return self.open_k is not None and self.n_replied == self.n_live

    def unanswered(self, dead: np.ndarray) -> np.ndarray:
        """Live sensors that have not answered the open epoch."""
        return np.flatnonzero(~self.replied & ~dead)

    def silent(self, dead: np.ndarray, *, now: float, longer_than: float, lockstep: bool = False) -> np.ndarray:
        """Live sensors that have not answered and were last heard more than ``longer_than`` ago.

        With ``lockstep`` none while the open epoch's last progress (its publishing's end or any sensor's
        answer) is ``longer_than`` ago or less. A lockstep epoch waits for every live answer, so answers
        still coming in mean a transport that is slow for this N (at N = 5000 the world's 10 000 publishes
        and the hosts' 5000 answers outlast 10 s), not sensors that are gone; once they stop, the sensors
        still unanswered have kept the world waiting with nothing else to do. Without lockstep every epoch
        closes on the clock and answers to it come all the time: only each sensor's own silence counts.
        """
        if lockstep and self.quiet(now) <= longer_than:
            return np.empty(0, dtype=np.intp)
        return np.flatnonzero(~self.replied & ~dead & (now - self.heard_at > longer_than))
