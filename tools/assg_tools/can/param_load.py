"""``assg-ctl param load FILE [--save]``: deploy a controller file params/ctl_<name>.ini on a
running ECU (docs/identification_ecu.md).

The file is read by the project's INI rules (:func:`assg_tools.ini_text.read_ini`) and mapped to
the firmware's parameter names by the schema (params/schema.toml): the key ``[section] key`` of
controller NAME is the ECU's ``NAME.section.key``.  Before anything is sent, the file must give
every CAN parameter of its controller, each within the schema's range (else ValueRefused, exit 2).

Then: every present value is read (the set to restore), the values that differ are written;
a write the ECU's cross-checks refuse only because of another value of the file still to come
(Rejected, Envelope, Infeasible) is retried after the others, until a pass makes no progress.
If some write is still refused, every value already written is put back (and read back), and the
load fails with the ECU's reason: the ParamResponse Result of each refused write and the
Diagnostics page 8 RejectReason / RejectParam.  Otherwise every value of the file is read back
and compared with the file's (to the precision of the ECU's format); ``--save`` then writes the
set to the ECU's store (Command Save) and checks that the ECU did not refuse it (Diagnostics
RejectedState).

Keys with ``firmware = false`` in the schema have no CAN id: the images use their build-time
value; the load names them on stderr and does not fail.
"""

from __future__ import annotations

import math
import os
import re
import sys
from dataclasses import dataclass
from typing import Callable

from .. import ini_text
from .. import schema as _schema
from .ecu import Ecu, EcuError, EcuRejected, EcuTimeout, ParamError, ValueRefused

#: the refusals that another value of the file, written later, may lift
RETRYABLE = ("Rejected", "Envelope", "Infeasible")
#: the read-back must equal the file's value to this (relative) and this (absolute, the Q16.16 LSB
#: of the fixed build, 1.5e-5, with a margin); float32 of the float build is 6e-8 relative
REL_TOL, ABS_TOL = 1e-6, 3.1e-5


@dataclass(frozen=True)
class Item:
    name: str          # the ECU's name, "pid.pid.kp"
    key: str           # the file's "section.key"
    kind: str          # "Real" or "U32"
    value: float | int


class LoadRefused(EcuRejected):
    """The ECU refused the file; its set is as it was before the load."""


def controller_of(path: str, controllers) -> str:
    m = re.fullmatch(r"ctl_(\w+)\.ini", os.path.basename(path))
    if not m or m.group(1) not in controllers:
        raise ValueError(f"{path}: not a controller file params/ctl_<name>.ini of one of "
                         f"{', '.join(controllers)} (give --controller NAME)")
    return m.group(1)


def plan(path: str, controller: str | None = None) -> tuple[list[Item], list[str]]:
    """The writes of a file: the items, and the keys that have no CAN id.  Raises ValueError
    (ValueRefused for a value outside its range) before anything is sent."""
    sch = _schema.load()
    ctl = controller if controller is not None else controller_of(path, sch.controllers)
    if ctl not in sch.controllers:
        raise ValueError(f"--controller {ctl}: not one of {', '.join(sch.controllers)}")
    try:
        ini = ini_text.read_ini(path)
    except OSError as e:
        raise ValueError(f"{path}: {e.strerror or e}") from None
    items: list[Item] = []
    no_id: list[str] = []
    known = set()
    missing = []
    for p in sch.of(ctl):
        sec, key = p.name.split(".", 1)
        known.add(p.name)
        text = ini.get(sec, {}).get(key)
        if text is None:
            if p.firmware:
                missing.append(p.name)
            continue
        if not p.firmware:
            no_id.append(p.name)
            continue
        try:
            x = float(text)
        except ValueError:
            raise ValueRefused(f"{path}: [{sec}] {key} = {text!r}: not a number") from None
        if not math.isfinite(x) or not p.lo <= x <= p.hi:
            raise ValueRefused(f"{path}: [{sec}] {key} = {text}: outside its range [{p.lo:g}, {p.hi:g}]")
        if p.type == "u32":
            if not x.is_integer():
                raise ValueRefused(f"{path}: [{sec}] {key} = {text}: not an integer")
            items.append(Item(f"{ctl}.{p.name}", p.name, "U32", int(x)))
        else:
            items.append(Item(f"{ctl}.{p.name}", p.name, "Real", x))
    if missing:
        raise ValueError(f"{path}: the file of {ctl} must give {', '.join(missing)}")
    extra = [f"{s}.{k}" for s, kv in ini.items() for k in kv if f"{s}.{k}" not in known]
    if extra:
        raise ValueError(f"{path}: {', '.join(extra)}: not a parameter of {ctl} (params/schema.toml)")
    return items, no_id


def _same(a: float | int, b: float | int) -> bool:
    return abs(float(a) - float(b)) <= max(REL_TOL * abs(float(b)), ABS_TOL)


def _write_all(ecu: Ecu, todo: list[tuple[int, str, float | int]],
               done: Callable[[int], None]) -> dict[int, ParamError]:
    """Write (pid, kind, value) in passes until none makes progress: the refusals left."""
    pending = list(todo)
    while True:
        refused: dict[int, ParamError] = {}
        left = []
        for pid, kind, value in pending:
            try:
                ecu.write_param(pid, value, kind=kind)
                done(pid)
            except ParamError as e:
                if e.result not in RETRYABLE:
                    refused[pid] = e
                    return refused
                refused[pid] = e
                left.append((pid, kind, value))
        if not left or len(left) == len(pending):
            return refused
        pending = left


def _reject_text(ecu: Ecu) -> str:
    """Diagnostics page 8: RejectReason and RejectParam of the last refusal."""
    try:
        d = ecu.diagnostics(fresh=True)
    except EcuTimeout:
        return ""
    msg = ecu.db.get_message_by_name("Diagnostics")
    sig = {s.name: s for s in msg.signals}

    def named(name: str) -> str:
        v = d.get(name)
        ch = sig[name].choices or {}
        return str(ch.get(int(v), v)) if v is not None else "?"

    param = d.get("RejectParam")
    pname = ecu.param_names().get(int(param), str(param)) if param is not None else "?"
    return f"; Diagnostics: RejectReason {named('RejectReason')}, RejectParam {pname}"


def load(ecu: Ecu, path: str, controller: str | None = None, save: bool = False,
         log: Callable[[str], None] = lambda s: print(s, file=sys.stderr)) -> list[tuple[str, float | int]]:
    """Load a controller file into the ECU, verify every value, optionally save: the (name, value)
    read back.  Raises LoadRefused (the ECU's set restored), ValueError/ValueRefused (nothing sent)."""
    items, no_id = plan(path, controller)
    for k in no_id:
        log(f"assg-ctl: note: {k} has no CAN parameter: the ECU keeps its build-time value")
    ids = {it.name: ecu.param_id(it.name) for it in items}
    old = {ids[it.name]: ecu.read_param_full(ids[it.name]) for it in items}
    todo = [(ids[it.name], it.kind, it.value) for it in items if not _same(old[ids[it.name]].value, it.value)]
    written: list[int] = []
    refused = _write_all(ecu, todo, written.append)
    if refused:
        why = "; ".join(f"{e}" for e in refused.values())
        why += _reject_text(ecu)
        _restore(ecu, written, old)
        raise LoadRefused(f"{path}: the ECU refused the file, its parameters are unchanged: {why}",
                          next(iter(refused.values())).result)
    back = []
    bad = []
    for it in items:
        v = ecu.read_param(ids[it.name])
        back.append((it.name, v))
        if not _same(v, it.value):
            bad.append(f"{it.name} reads {v} (file {it.value})")
    if bad:
        _restore(ecu, written, old)
        raise LoadRefused(f"{path}: the read-back differs, the old parameters are restored: {'; '.join(bad)}")
    if save:
        before = ecu.diagnostics(fresh=True).get("RejectedState", 0)
        ecu.save()
        after = ecu.diagnostics(fresh=True).get("RejectedState", 0)
        if after != before:
            raise EcuRejected(f"{path}: loaded and verified, but the ECU refused Save (RejectedState "
                              f"{before} -> {after}; not in RUN?)", "State")
    return back


def _restore(ecu: Ecu, written: list[int], old) -> None:
    """Put the written parameters back to their old values (in passes, as the load)."""
    todo = [(pid, old[pid].kind, old[pid].value) for pid in reversed(written)]
    left = _write_all(ecu, todo, lambda pid: None)
    if left:
        raise EcuError("the load was refused and restoring the old parameters failed too: "
                       + "; ".join(str(e) for e in left.values()))
    for pid in written:
        if not _same(ecu.read_param(pid), old[pid].value):
            raise EcuError(f"restoring parameter {pid} failed: it does not read its old value")
