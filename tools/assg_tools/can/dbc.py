"""The DBC (firmware/can/assg.dbc, the single source of truth of the protocol)
and the node-id translation.

Every identifier in the DBC is that of node 1; node n (1..31) uses
``dbc_id - 1 + n``.  :class:`IdMap` maps a frame's identifier back to its
message and node.
"""

from __future__ import annotations

import difflib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import cantools
from cantools.database.can import Database, Message

#: The package's copy: a symlink to ../../../firmware/can/assg.dbc.
PACKAGE_DBC = Path(__file__).resolve().parent.parent / "data" / "assg.dbc"
#: Environment variable that names another DBC (the --dbc option wins over it).
DBC_ENV = "ASSG_DBC"

NODE_MIN = 1
NODE_MAX = 31

#: Messages the master sends (E2E protected: CRC in byte 0, counter in byte 1).
MASTER = "Master"
ECU = "ECU"


class DbcError(Exception):
    """The DBC cannot be found or does not describe the assg protocol."""


def dbc_path(path: str | os.PathLike | None = None) -> Path:
    """The DBC to use: ``path`` if given, else ``$ASSG_DBC``, else the package's copy."""
    if path is None:
        path = os.environ.get(DBC_ENV) or PACKAGE_DBC
    p = Path(path)
    if not p.is_file():
        raise DbcError(f"DBC not found: {p} (give --dbc PATH or set {DBC_ENV})")
    return p


_cache: dict[tuple[str, float], Database] = {}


def load_db(path: str | os.PathLike | Database | None = None) -> Database:
    """Load (and cache) the DBC; a ``Database`` passes through."""
    if isinstance(path, Database):
        return path
    p = dbc_path(path)
    key = (str(p.resolve()), p.stat().st_mtime)
    db = _cache.get(key)
    if db is None:
        try:
            db = cantools.database.load_file(str(p), database_format="dbc", strict=True)
        except (cantools.database.UnsupportedDatabaseFormatError, UnicodeDecodeError, ValueError) as e:
            raise DbcError(f"{p}: not a readable DBC: {' '.join(str(e).split())}") from None
        _check_db(db, p)
        _cache[key] = db
    return db


def _check_db(db: Database, p: Path) -> None:
    names = {m.name for m in db.messages}
    need = {"Command", "Reference", "Setpoint", "ParamRequest", "ParamResponse", "Status",
            "Diagnostics", "TelemetryFast", "Heartbeat"}
    missing = need - names
    if missing:
        raise DbcError(f"{p}: not the assg DBC (missing {', '.join(sorted(missing))})")


def check_node(node: int) -> int:
    node = int(node)
    if not NODE_MIN <= node <= NODE_MAX:
        raise ValueError(f"node id {node} outside {NODE_MIN}..{NODE_MAX}")
    return node


def node_frame_id(dbc_id: int, node: int) -> int:
    """The identifier of a message (given by its DBC id, node 1) for node ``node``."""
    return dbc_id - 1 + check_node(node)


def is_e2e(msg: Message) -> bool:
    """True for the master-to-ECU messages that carry CRC and Counter (E2E Profile 1)."""
    sigs = {s.name for s in msg.signals}
    return MASTER in msg.senders and {"CRC", "Counter"} <= sigs


def e2e_messages(db: Database) -> list[Message]:
    return [m for m in db.messages if is_e2e(m)]


def ecu_messages(db: Database) -> list[Message]:
    return [m for m in db.messages if ECU in m.senders]


@dataclass(frozen=True)
class Frame:
    """What an identifier means: the message and the node that it belongs to."""

    message: Message
    node: int

    @property
    def name(self) -> str:
        return self.message.name


class IdMap:
    """Identifier <-> (message, node) for all nodes 1..31 (or the given ones)."""

    def __init__(self, db: Database, nodes: Iterable[int] | None = None) -> None:
        self.db = db
        self.nodes = tuple(sorted(check_node(n) for n in (nodes or range(NODE_MIN, NODE_MAX + 1))))
        self._by_id: dict[int, Frame] = {}
        for m in db.messages:
            for n in self.nodes:
                fid = node_frame_id(m.frame_id, n)
                if fid in self._by_id:  # pragma: no cover - a DBC with overlapping blocks
                    other = self._by_id[fid]
                    raise DbcError(f"id 0x{fid:X}: {m.name} node {n} collides with "
                                   f"{other.name} node {other.node}")
                self._by_id[fid] = Frame(m, n)

    def lookup(self, can_id: int, is_extended: bool = False) -> Frame | None:
        """The message and node of a standard frame identifier, None if unknown."""
        if is_extended:
            return None
        return self._by_id.get(can_id)

    def frame_id(self, name: str, node: int) -> int:
        return node_frame_id(self.db.get_message_by_name(name).frame_id, node)


def message(db: Database, name: str) -> Message:
    try:
        return db.get_message_by_name(name)
    except KeyError:
        raise DbcError(f"message {name!r} not in the DBC") from None


def choices(db: Database, msg: str, sig: str) -> dict[int, str]:
    """The VAL_ table of a signal as {value: name}."""
    s = message(db, msg).get_signal_by_name(sig)
    return {int(k): str(v) for k, v in (s.choices or {}).items()}


def choice_value(db: Database, msg: str, sig: str, name: str | int, what: str | None = None) -> int:
    """A VAL_ value by name (case-insensitive) or number; ValueError with the valid names."""
    table = choices(db, msg, sig)
    if isinstance(name, int) or (isinstance(name, str) and name.strip().isdigit()):
        v = int(name)
        if v not in table:
            raise ValueError(f"{what or sig} {v} is not one of {_names(table)}")
        return v
    low = {n.lower(): v for v, n in table.items()}
    key = str(name).strip().lower()
    if key in low:
        return low[key]
    raise ValueError(f"unknown {what or sig} {name!r}: one of {_names(table)}")


def choice_name(db: Database, msg: str, sig: str, value: int) -> str:
    v = int(value)
    return choices(db, msg, sig).get(v, str(v))


def _names(table: dict[int, str]) -> str:
    return ", ".join(table.values())


def param_table(db: Database) -> dict[int, str]:
    """Parameter id -> name (the VAL_ table of ParamRequest.ParamId)."""
    return choices(db, "ParamRequest", "ParamId")


def param_id(db: Database, name_or_id: str | int) -> int:
    """A parameter id from its name ("assg.pid.kp") or number ("73", 73)."""
    table = param_table(db)
    if isinstance(name_or_id, int):
        pid = name_or_id
    elif str(name_or_id).strip().isdigit():
        pid = int(str(name_or_id).strip())
    else:
        by_name = {v: k for k, v in table.items()}
        key = str(name_or_id).strip()
        if key in by_name:
            return by_name[key]
        close = difflib.get_close_matches(key, by_name, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise KeyError(f"unknown parameter {key!r}{hint}")
    if pid < 0 or pid > 0xFFFF:
        raise KeyError(f"parameter id {pid} outside 0..65535")
    return pid


def param_name(db: Database, pid: int) -> str:
    return param_table(db).get(int(pid), f"#{int(pid)}")


def cycle_ms(msg: Message) -> int | None:
    """GenMsgCycleTime of a cyclic message (None for event messages)."""
    if msg.cycle_time and (msg.send_type in (None, "Cyclic", 0, "0")):
        return int(msg.cycle_time)
    return None
