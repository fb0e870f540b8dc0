"""Two ECUs answering as one node: told from the Tick of their Status frames.

Status.Tick counts the ECU's control ticks since its start, and one ECU sends Status every
can.status_ms, so from one ECU each Status carries a larger Tick than the one before; an ECU
that restarts goes back once.  Two ECUs with the same node id on one bus (two vECUs on one group,
or two boards with the same can.node_id) interleave two Tick sequences: with the same Status
period their Ticks are in one residue class, so at least every other Status goes back or repeats.
:class:`TickWatch` reports a node whose Tick went back twice within :data:`WINDOW` Status frames:
a tool then says so and stops instead of mixing the two ECUs' frames as one's.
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
        self._back: dict[int, deque] = {}
        self.conflicts: dict[int, str] = {}

    def add(self, node: int, tick: int) -> str | None:
        last = self._last.get(node)
        self._last[node] = tick
        h = self._back.setdefault(node, deque(maxlen=self.window))
        h.append(None if last is None or tick > last else (last, tick))
        steps = [x for x in h if x is not None]
        if len(steps) < 2:
            return None
        if node not in self.conflicts:
            (a, b), (c, d) = steps[-2], steps[-1]
            self.conflicts[node] = conflict_message(
                node, f"its Status Tick went back twice within {len(h)} Status frames: {a} -> {b}, {c} -> {d}")
        return self.conflicts[node]
