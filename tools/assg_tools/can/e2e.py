"""AUTOSAR E2E Profile 1, variant 1A, as the assg master-to-ECU messages use it.

* CRC-8, polynomial 0x1D, init 0x00, xor-out 0x00, not reflected (the check
  value of b"123456789" is 0x37), in byte 0.
* It covers the 16-bit data id, which is the frame's actual 11-bit CAN
  identifier (low byte, then high byte), then bytes 1..DLC-1.
* The alive counter is the low nibble of byte 1; it runs 0..14 and wraps to 0
  (15 is invalid), one sequence for all four master messages to one ECU
  (docs/protocol.md).

The receiving ECU (firmware/app/ecu_e2e.c) accepts the first frame of a
session, then a frame whose counter advanced by 1..3 (mod 15), or one whose
counter is the resync candidate + 1.  It rejects a repeated (delta 0) or stale
(delta > 3) counter, and the rejected counter becomes the resync candidate.
:class:`CounterCheck` is that rule (the tools use it to annotate logged master
frames).
"""

from __future__ import annotations

import threading

POLY = 0x1D
COUNTER_MOD = 15  # values 0..14
COUNTER_MAX = COUNTER_MOD - 1
MAX_DELTA = 3


def _make_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = ((c << 1) ^ POLY) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table.append(c)
    return tuple(table)


_TABLE = _make_table()


def crc8(data: bytes | bytearray | memoryview, crc: int = 0x00) -> int:
    """CRC-8 (SAE J1850 polynomial 0x1D) with init ``crc`` and no xor-out."""
    for b in bytes(data):
        crc = _TABLE[crc ^ b]
    return crc


def data_id_bytes(can_id: int) -> bytes:
    """The 16-bit data id as the CRC sees it: low byte, then high byte."""
    return bytes((can_id & 0xFF, (can_id >> 8) & 0xFF))


def e2e_crc(can_id: int, frame: bytes | bytearray) -> int:
    """The CRC of ``frame`` (byte 0 is ignored) sent with identifier ``can_id``."""
    return crc8(data_id_bytes(can_id) + bytes(frame[1:]))


def protect(can_id: int, frame: bytes | bytearray, counter: int) -> bytes:
    """Put ``counter`` into the low nibble of byte 1 and the CRC into byte 0."""
    if not 0 <= counter <= COUNTER_MAX:
        raise ValueError(f"E2E counter {counter} outside 0..{COUNTER_MAX}")
    if len(frame) < 2:
        raise ValueError("an E2E frame has at least 2 bytes")
    b = bytearray(frame)
    b[1] = (b[1] & 0xF0) | counter
    b[0] = e2e_crc(can_id, b)
    return bytes(b)


def crc_ok(can_id: int, frame: bytes | bytearray) -> bool:
    return len(frame) >= 2 and frame[0] == e2e_crc(can_id, frame)


def counter_of(frame: bytes | bytearray) -> int:
    return frame[1] & 0x0F


def next_counter(counter: int) -> int:
    return (counter + 1) % COUNTER_MOD


def counter_delta(new: int, old: int) -> int:
    """How far ``new`` is ahead of ``old`` (0..14)."""
    return (new - old) % COUNTER_MOD


class AliveCounter:
    """The sender's counter of one message type: 0, 1, ..., 14, 0, ...  Thread-safe."""

    def __init__(self, start: int = 0) -> None:
        if not 0 <= start <= COUNTER_MAX:
            raise ValueError(f"E2E counter {start} outside 0..{COUNTER_MAX}")
        self._next = start
        self._lock = threading.Lock()

    def peek(self) -> int:
        return self._next

    def take(self) -> int:
        with self._lock:
            c = self._next
            self._next = next_counter(c)
            return c


class CounterCheck:
    """The receiver's counter rule (one sequence per ECU), as firmware/app/ecu_e2e.c.

    :meth:`check` returns "ok", "repeated", "stale" or "invalid" (15) and, like
    the ECU, only moves the reference on "ok".
    """

    def __init__(self) -> None:
        self.ref: int | None = None
        self.candidate: int | None = None

    def check(self, counter: int) -> str:
        if not 0 <= counter <= COUNTER_MAX:
            return "invalid"
        if self.ref is None:
            self.ref, self.candidate = counter, None
            return "ok"
        d = counter_delta(counter, self.ref)
        if 1 <= d <= MAX_DELTA or (self.candidate is not None and counter_delta(counter, self.candidate) == 1):
            self.ref, self.candidate = counter, None
            return "ok"
        self.candidate = counter
        return "repeated" if d == 0 else "stale"
