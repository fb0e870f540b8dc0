"""Bus load with worst-case bit stuffing.

A classic standard (11-bit) data frame of DLC bytes takes, with the 3-bit
intermission, ``47 + 8*DLC`` bits plus at most ``floor((34 + 8*DLC - 1) / 4)``
stuff bits (34 + 8*DLC bits of it are subject to stuffing); an extended frame
``67 + 8*DLC`` plus ``floor((54 + 8*DLC - 1) / 4)``.
"""

from __future__ import annotations

import collections
import threading
import time
from dataclasses import dataclass, field

from cantools.database.can import Database

from . import dbc as _dbc

DEFAULT_BITRATE = 500_000
#: The ECU's telemetry messages (can.telem_fast_ms drives TelemetryFast,
#: can.telem_ctl_ms the others).
TELEMETRY = ("TelemetryFast", "ControlGains", "ControlSliding", "ControlPredictor", "Pressures")
#: ECU transmit budget at the default rates, % of the bus.
ECU_BUDGET_PERCENT = 30.0


def frame_bits(dlc: int, extended: bool = False) -> int:
    """Worst-case length of one data frame in bits, intermission included."""
    n = 8 * int(dlc)
    if extended:
        return 67 + n + (54 + n - 1) // 4
    return 47 + n + (34 + n - 1) // 4


def db_bitrate(db: Database) -> int:
    """The DBC's Baudrate attribute, else 500 kbit/s."""
    try:
        return int(db.dbc.attributes["Baudrate"].value)
    except (AttributeError, KeyError, TypeError, ValueError):
        return DEFAULT_BITRATE


@dataclass(frozen=True)
class LoadRow:
    name: str
    sender: str
    dlc: int
    bits: int
    period_ms: float

    @property
    def frames_per_s(self) -> float:
        return 1000.0 / self.period_ms

    @property
    def bits_per_s(self) -> float:
        return self.bits * self.frames_per_s

    def percent(self, bitrate: int) -> float:
        return 100.0 * self.bits_per_s / bitrate


@dataclass
class LoadTable:
    bitrate: int
    rows: list[LoadRow] = field(default_factory=list)

    def bits_per_s(self, sender: str | None = None) -> float:
        return sum(r.bits_per_s for r in self.rows if sender is None or r.sender == sender)

    def percent(self, sender: str | None = None) -> float:
        return 100.0 * self.bits_per_s(sender) / self.bitrate


def load_table(db: Database, bitrate: int | None = None,
               periods_ms: dict[str, float] | None = None) -> LoadTable:
    """The periodic traffic of one node: every cyclic message at its
    GenMsgCycleTime (or the period given in ``periods_ms``)."""
    table = LoadTable(bitrate or db_bitrate(db))
    periods_ms = periods_ms or {}
    for m in db.messages:
        period = periods_ms.get(m.name, _dbc.cycle_ms(m))
        if not period:
            continue
        sender = m.senders[0] if m.senders else "?"
        table.rows.append(LoadRow(m.name, sender, m.length, frame_bits(m.length, m.is_extended_frame),
                                  float(period)))
    return table


def telemetry_periods(period_ms: float) -> dict[str, float]:
    return {name: period_ms for name in TELEMETRY}


class LoadMeter:
    """Observed bus load: frames of the last ``window`` seconds, worst-case stuffing."""

    def __init__(self, window: float = 1.0) -> None:
        self.window = window
        self._q: collections.deque[tuple[float, int]] = collections.deque()
        self._bits = 0
        self._lock = threading.Lock()
        self.t0 = time.monotonic()

    def add(self, dlc: int, extended: bool = False, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        b = frame_bits(dlc, extended)
        with self._lock:
            self._q.append((now, b))
            self._bits += b
            self._trim(now)

    def _trim(self, now: float) -> None:
        while self._q and self._q[0][0] <= now - self.window:
            self._bits -= self._q.popleft()[1]

    def rate(self, now: float | None = None) -> tuple[float, float]:
        """(bits/s, frames/s) over the window (or the time since start, if shorter)."""
        now = time.monotonic() if now is None else now
        with self._lock:
            self._trim(now)
            span = min(self.window, max(now - self.t0, 1e-3))
            return self._bits / span, len(self._q) / span
