"""Decoding frames of any node with the DBC, the decoded-signal CSV, and a
listener that keeps a Notifier alive through receive errors.

Decoded CSV (``assg-log --decoded out.csv``): **one row per frame**, wide.
Columns: ``time`` (the frame's timestamp, s), ``node``, ``message`` (DBC name,
empty for an unknown identifier), ``id`` (hex), ``dlc``, ``data`` (hex),
``e2e`` (master frames only: ok, crc, dlc, repeated, stale, invalid, as the ECU
would judge them from the frames in the log), then one column
``<Message>.<Signal>`` for every signal of the DBC; a row fills only its own
message's signals (multiplexed messages: the signals of the page/kind in the
frame).  VAL_ signals are written by name (``Run``, ``assg.pid.kp``), numbers
in physical units with up to 9 significant digits.
"""

from __future__ import annotations

import csv
import threading
from dataclasses import dataclass, field
from typing import Any, Iterator

import can
from cantools.database.can import Database

from . import dbc as _dbc
from . import e2e

FIXED_COLUMNS = ("time", "node", "message", "id", "dlc", "data", "e2e")


@dataclass
class Decoded:
    name: str
    node: int
    signals: dict[str, Any] = field(default_factory=dict)
    e2e: str = ""           # master frames: ok / crc / dlc / repeated / stale / invalid
    error: str = ""         # decoding failed


class FrameDecoder:
    """Decodes frames of every node (1..31 or ``nodes``) and checks the E2E of master frames."""

    def __init__(self, db: Database, nodes: list[int] | None = None, decode_choices: bool = True) -> None:
        self.db = db
        self.ids = _dbc.IdMap(db, nodes)
        self.decode_choices = decode_choices
        self._checks: dict[int, e2e.CounterCheck] = {}  # one sequence per node

    def decode(self, msg: can.Message) -> Decoded | None:
        if msg.is_error_frame or msg.is_remote_frame:
            return None
        f = self.ids.lookup(msg.arbitration_id, msg.is_extended_id)
        if f is None:
            return None
        m = f.message
        out = Decoded(m.name, f.node)
        data = bytes(msg.data)
        if _dbc.is_e2e(m):
            if len(data) != m.length:
                out.e2e = "dlc"
            elif not e2e.crc_ok(msg.arbitration_id, data):
                out.e2e = "crc"
            else:
                chk = self._checks.setdefault(f.node, e2e.CounterCheck())
                out.e2e = chk.check(e2e.counter_of(data))
        try:
            out.signals = m.decode(data, decode_choices=self.decode_choices, scaling=True)
        except Exception as exc:  # wrong length, unknown multiplexer value
            out.error = str(exc) or type(exc).__name__
        return out


def signal_columns(db: Database) -> list[str]:
    cols = []
    for m in db.messages:
        for s in m.signals:
            cols.append(f"{m.name}.{s.name}")
    return cols


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return format(v, ".9g")
    return str(v)


class DecodedCsvWriter(can.Listener):
    """Writes the decoded CSV (see the module doc)."""

    def __init__(self, path: str, db: Database, nodes: list[int] | None = None) -> None:
        self.path = path
        self.decoder = FrameDecoder(db, nodes)
        self.columns = list(FIXED_COLUMNS) + signal_columns(db)
        self._index = {c: i for i, c in enumerate(self.columns)}
        self._file = open(path, "w", newline="", encoding="utf-8")
        self._csv = csv.writer(self._file)
        self._csv.writerow(self.columns)
        self._lock = threading.Lock()
        self.rows = 0

    def on_message_received(self, msg: can.Message) -> None:
        d = self.decoder.decode(msg)
        row = [""] * len(self.columns)
        row[0] = f"{msg.timestamp:.6f}"
        row[3] = f"{msg.arbitration_id:X}"
        row[4] = str(msg.dlc)
        row[5] = bytes(msg.data).hex()
        if d is not None:
            row[1] = str(d.node)
            row[2] = d.name
            row[6] = d.e2e
            for k, v in d.signals.items():
                i = self._index.get(f"{d.name}.{k}")
                if i is not None:
                    row[i] = _cell(v)
        with self._lock:
            if self._file.closed:
                return
            self._csv.writerow(row)
            self.rows += 1

    def on_error(self, exc: Exception) -> None:
        raise NotImplementedError  # ErrorCounter handles receive errors

    def stop(self) -> None:
        with self._lock:
            if not self._file.closed:
                self._file.close()


def iter_log_signals(path: str, db: Database, wanted: set[str]) -> Iterator[tuple[str, int, float, dict]]:
    """(message name, node, timestamp, physical signals) of every frame of a python-can log whose message is in
    ``wanted``; error and remote frames and frames that do not decode (a wrong length) are left out."""
    ids = _dbc.IdMap(db)
    with can.LogReader(path) as reader:
        for m in reader:
            if m.is_error_frame or m.is_remote_frame:
                continue
            f = ids.lookup(m.arbitration_id, m.is_extended_id)
            if f is None or f.name not in wanted:
                continue
            try:
                sig = f.message.decode(bytes(m.data), decode_choices=False)
            except Exception:  # a frame of the wrong length: not a sample
                continue
            yield f.name, f.node, float(m.timestamp), sig


def is_decoded_csv(path: str) -> bool:
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = f.readline()
    except OSError:
        return False
    return head.startswith(",".join(FIXED_COLUMNS[:3]))


def read_decoded_csv(path: str) -> Iterator[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as f:
        yield from csv.DictReader(f)


class ErrorCounter(can.Listener):
    """Counts receive errors (``on_error``) so that one malformed frame or
    udp_multicast datagram does not end the Notifier thread (python-can 4.6.1
    ends it unless a listener implements on_error).  After ``limit`` errors in a
    row without one good frame (a dead bus) it re-raises, which ends the thread."""

    def __init__(self, limit: int = 1000, report=None) -> None:
        self.limit = limit
        self.errors = 0
        self.consecutive = 0
        self.last: Exception | None = None
        self.fatal: Exception | None = None
        self._report = report

    def on_message_received(self, msg: can.Message) -> None:
        self.consecutive = 0

    def on_error(self, exc: Exception) -> None:
        self.errors += 1
        self.consecutive += 1
        self.last = exc
        if self._report is not None and self.errors == 1:
            self._report(exc)
        if self.consecutive >= self.limit:
            self.fatal = exc
            raise exc

    def stop(self) -> None:
        pass
