"""Two ECUs answering as one node: told from the Tick of their Status frames.

Status.Tick counts the ECU's control ticks since its start, and one ECU sends Status every
can.status_ms, so from one ECU each Status carries a larger Tick than the one before; an ECU
that restarts goes back once and counts up from there.  Two ECUs with the same node id on one
bus (two vECUs on one group, or two boards with the same can.node_id) interleave two Tick
sequences: with the same Status period their Ticks are in one residue class, so a Status goes
back (or repeats) and one of the next two is above the Tick before that step again, the other
ECU's sequence going on.  :class:`TickWatch` reports a node where this happens twice within
:data:`WINDOW` Status frames (four frames of two interleaved ECUs, 0.2 s at can.status_ms 100):
a tool then says so and stops instead of mixing two ECUs' frames as one's.  Restarts do not
count, however often: after one the Ticks stay below the Tick before it (until the new run's
count passes the old one, far outside the window).
"""

from __future__ import annotations

from collections import deque

#: Status frames (of one node) in which two backward steps mean two ECUs (1 s at can.status_ms 100)
WINDOW = 10


def conflict_message(node: int, detail: str) -> str:
    return (f"two ECUs answer as node {node} ({detail}): give each ECU its own node id "
            f"(can.node_id, --node) or its own bus")


class TickWatch:
    """Feed it every Status (node, Tick); :meth:`add` returns a one-line message once a node's
    Ticks show two ECUs, else None.  ``conflicts`` keeps the message of every such node."""

    def __init__(self, window: int = WINDOW) -> None:
        self.window = window
        self._last: dict[int, int] = {}
        self._high: dict[int, tuple[int | None, int]] = {}  # (the Tick before the latest backward step, frame no.)
        self._events: dict[int, deque] = {}
        self._n: dict[int, int] = {}
        self.conflicts: dict[int, str] = {}

    def add(self, node: int, tick: int) -> str | None:
        n = self._n[node] = self._n.get(node, 0) + 1
        last, (high, since) = self._last.get(node), self._high.get(node, (None, 0))
        self._last[node] = tick
        if last is not None and tick <= last:      # back (or repeated): remember where from, for 2 frames
            self._high[node] = (last if high is None or n - since > 2 else max(high, last), n)
        elif high is not None and n - since > 2:
            self._high[node] = (None, 0)
        if high is not None and n - since <= 2 and tick > high:   # and above it again: two sequences
            self._high[node] = (None, 0)
            ev = self._events.setdefault(node, deque())
            ev.append((n, high, last, tick))
            while ev and ev[0][0] <= n - self.window:
                ev.popleft()
            if len(ev) >= 2 and node not in self.conflicts:
                (_, a, b, c), (_, d, e, f) = ev[-2], ev[-1]
                self.conflicts[node] = conflict_message(
                    node, f"its Status Tick interleaves two sequences: {a} -> {b} -> {c}, {d} -> {e} -> {f}")
        return self.conflicts.get(node)
