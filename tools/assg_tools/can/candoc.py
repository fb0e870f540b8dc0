"""Write docs/can.md from the DBC.

    PYTHONPATH=tools .venv/bin/python -m assg_tools.can.candoc firmware/can/assg.dbc > docs/can.md

tests/python/test_can_doc.py fails when docs/can.md differs from this output.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import Sequence

from cantools.database.can import Database, Message, Signal

from . import busload, e2e
from . import dbc as _dbc

SOURCE = "firmware/can/assg.dbc"
COMMAND = "PYTHONPATH=tools .venv/bin/python -m assg_tools.can.candoc firmware/can/assg.dbc > docs/can.md"

#: Which parameter sets the period of each cyclic message (docs; the DBC has the defaults).
PERIOD_PARAM = {
    "TelemetryFast": "can.telem_fast_ms",
    "ControlGains": "can.telem_ctl_ms",
    "ControlSliding": "can.telem_ctl_ms",
    "ControlPredictor": "can.telem_ctl_ms",
    "Pressures": "can.telem_ctl_ms",
    "Status": "can.status_ms",
    "Diagnostics": "can.diag_ms (all pages)",
    "Heartbeat": "can.heartbeat_ms",
    "Command": "master (keep-alive; ECU timeout can.master_timeout_ms)",
    "XcpCommand": "XCP master (command)",
    "XcpResponse": "answer (XCP slave)",
}


def _num(v: float | int | None) -> str:
    if v is None:
        return ""
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return str(int(v))
    return f"{v:.6g}"


def _esc(text: str | None) -> str:
    return (text or "").replace("|", "\\|").replace("\n", " ")


def _comment(obj) -> str:
    c = obj.comment
    if isinstance(c, dict):
        c = c.get(None) or next(iter(c.values()), "")
    return _esc(c)


def _type(s: Signal) -> str:
    if s.is_float:
        return f"float{s.length}"
    return f"{'int' if s.is_signed else 'uint'}{s.length}"


def _bits(s: Signal) -> str:
    if s.byte_order == "little_endian":
        lo, hi = s.start, s.start + s.length - 1
        return f"{lo}" if lo == hi else f"{lo}..{hi}"
    return f"{s.start} (big-endian) len {s.length}"


def _range(s: Signal) -> str:
    if s.minimum is None and s.maximum is None:
        return ""
    return f"{_num(s.minimum)} .. {_num(s.maximum)}"


def _values(s: Signal, limit: int = 16) -> str:
    if not s.choices:
        return ""
    items = [f"{int(k)} {v}" for k, v in s.choices.items()]
    if len(items) > limit:
        return f"{len(items)} names (the table below)"
    return ", ".join(items)


def _mux(m: Message, s: Signal) -> str:
    if s.is_multiplexer:
        return "multiplexer"
    if s.multiplexer_ids:
        mux = m.get_signal_by_name(s.multiplexer_signal)
        names = []
        for i in s.multiplexer_ids:
            n = (mux.choices or {}).get(i)
            names.append(f"{s.multiplexer_signal} = {i}" + (f" ({n})" if n is not None else ""))
        return ", ".join(names)
    return ""


def _ordered(m: Message) -> list[Signal]:
    """Signals in DBC order, those of a multiplexed page grouped by page."""
    idx = {id(s): i for i, s in enumerate(m.signals)}
    return sorted(m.signals, key=lambda s: (min(s.multiplexer_ids) if s.multiplexer_ids else -1, idx[id(s)]))


def _period(m: Message) -> str:
    c = _dbc.cycle_ms(m)
    return f"{c} ms" if c else "event"


def _idrange(m: Message) -> str:
    return f"0x{m.frame_id:03X}..0x{m.frame_id - 1 + _dbc.NODE_MAX:03X}"


def _pct(x: float) -> str:
    return f"{x:.2f} %"


def global_comment(path) -> str:
    """The DBC's network comment (``CM_ "...";``), which cantools does not keep."""
    text = open(path, encoding="utf-8", errors="replace").read()
    m = re.search(r'^CM_\s+"((?:[^"\\]|\\.)*)"\s*;', text, re.M)
    return m.group(1) if m else ""


def render(db: Database, global_comment: str = "") -> str:
    br = busload.db_bitrate(db)
    out: list[str] = []
    w = out.append
    w("# CAN protocol of the assg ECU")
    w("")
    w(f"<!-- Generated from {SOURCE} by assg_tools.can.candoc; do not edit. Regenerate with:")
    w(f"     {COMMAND}")
    w("     tests/python/test_can_doc.py fails when this file is stale. -->")
    w("")
    w(f"Written from the DBC `{SOURCE}` (VERSION \"{db.version or ''}\"), the single source of "
      "truth of the protocol. The tools (`assg-ctl`, `assg-log`, `assg-monitor`, `assg-plot`, the "
      "`assg_tools.can.Ecu` API) are described in [tools.md](tools.md).")
    w("")
    if global_comment:
        w(f"> {_esc(global_comment)}")
        w("")
    w(f"Bus: classic CAN, 11-bit identifiers, {br // 1000} kbit/s (DBC attribute `Baudrate`). Nodes:")
    w("")
    for n in db.nodes:
        w(f"* **{n.name}**: {_esc(n.comment)}")
    w("")
    # ---- identifiers
    w("## Identifiers and rates")
    w("")
    w("Every identifier is its message's base plus the node id minus 1: **id = base − 1 + n** for "
      f"node n = {_dbc.NODE_MIN}..{_dbc.NODE_MAX} (parameter `can.node_id`). The bases are the DBC's "
      "identifiers, those of node 1. The heartbeat is the CANopen one, 0x700 + n.")
    w("")
    w("| Message | Base (node 1) | Node 1..31 | DLC | Sender | Period (default) | Set by | E2E |")
    w("|---|---|---|---|---|---|---|---|")
    for m in db.messages:
        w(f"| [{m.name}](#{m.name.lower()}) | 0x{m.frame_id:03X} | {_idrange(m)} | {m.length} | "
          f"{', '.join(m.senders)} | {_period(m)} | {PERIOD_PARAM.get(m.name, 'request' if _dbc.is_e2e(m) else 'answer')} "
          f"| {'yes' if _dbc.is_e2e(m) else ''} |")
    w("")
    w("Example: node 3 sends Status on 0x{:03X} and receives Command on 0x{:03X}.".format(
        _dbc.node_frame_id(db.get_message_by_name("Status").frame_id, 3),
        _dbc.node_frame_id(db.get_message_by_name("Command").frame_id, 3)))
    w("")
    # ---- E2E
    w("## E2E protection (master to ECU)")
    w("")
    names = ", ".join(m.name for m in _dbc.e2e_messages(db))
    w(f"{names} carry AUTOSAR E2E Profile 1, variant 1A:")
    w("")
    w("* **CRC** in byte 0: CRC-8, polynomial 0x1D, initial value 0x00, final xor 0x00, not "
      f"reflected (check value of `123456789`: 0x{e2e.crc8(b'123456789'):02X}). It is computed over the "
      "16-bit data id, which is the frame's actual 11-bit identifier (low byte, then high byte), "
      "followed by bytes 1..DLC−1.")
    w("* **Alive counter** in the low nibble of byte 1: 0..14, then 0 again (15 is invalid); one "
      "sequence for all four master messages to one ECU ([protocol.md](protocol.md)).")
    w("* The ECU accepts the first frame of a session, then a frame whose counter advanced by "
      "1..3 (mod 15). It rejects a repeated (delta 0) or stale (delta > 3) counter; the rejected "
      "counter becomes the resync candidate, and the next frame with candidate + 1 is accepted. "
      "After the master has been silent for the master timeout, the next frame starts a new session.")
    w("* A rejected frame changes nothing (the counter reference does not advance). Rejections are "
      "counted by reason in [Diagnostics](#diagnostics) pages 0 and 1: RejectedLength (DLC), "
      "RejectedCrc, RejectedCounter, RejectedRange, RejectedState (request not valid in the mode), "
      "RejectedFormat (extended identifier or remote frame).")
    w("* A new master session starts its counter at 0: the tools send two keep-alive Commands "
      "(Request None) before its first frame, so that frame is accepted whatever the ECU saw last.")
    w("")
    w("Test vectors (data id 0x0123, eight zero bytes apart from the counter):")
    w("")
    w("| Counter | Byte 0 (CRC) |")
    w("|---|---|")
    for c in range(3):
        w(f"| {c} | 0x{e2e.protect(0x0123, bytes(8), c)[0]:02X} |")
    w("")
    cmd = db.get_message_by_name("Command")
    w("Command Enable (Request 1, Controller 15 Keep):")
    w("")
    w("| Node | Id | Counter | Frame |")
    w("|---|---|---|---|")
    for node, c in ((1, 0), (1, 14), (3, 0)):
        fid = _dbc.node_frame_id(cmd.frame_id, node)
        raw = cmd.encode({"CRC": 0, "Counter": c, "Request": 1, "Controller": 15})
        w(f"| {node} | 0x{fid:03X} | {c} | `{e2e.protect(fid, raw, c).hex(' ').upper()}` |")
    w("")
    # ---- semantics
    w("## Requests")
    w("")
    w("* **Command** with Request None is the keep-alive. In RUN, if no valid master frame arrives "
      "within `can.master_timeout_ms` (default 500 ms) the ECU goes to FAULT with fault code "
      "MasterTimeout (9). Controller 15 (Keep) leaves the controller, 0..7 select one.")
    w("* Request validity by mode: Enable in IDLE (in RUN a no-op), Disable in RUN and IDLE, Reset "
      "only in FAULT, Save not in RUN; otherwise the frame is counted as RejectedState. An accepted "
      "Save runs once the motor command has been 0 for 100 ms (at rest: at the next tick; after a "
      "Disable, when the ramp to 0 is over).")
    w("* Every start but a power-on begins in FAULT with the reset's cause: WatchdogReset (8), "
      "CrashReset (11, a fault exception), StackOverflow (12), ClockFail (13, also a start on a "
      "fallback clock, where a board keeps the node off the bus), SoftwareReset (14), OtherReset "
      "(15: brown-out, reset pin); Reset clears it.")
    w("* **ParamRequest**: Op Read or Write; ParamId is the index of the firmware's parameter table "
      "(the names below); Kind must match the parameter's type: Real (float32) for real and "
      "coefficient parameters, U32 for integer ones. The ECU answers every ParamRequest that passed "
      "the E2E checks with a **ParamResponse** that echoes Counter, Op and ParamId and gives Result "
      "and the value in effect afterwards (the old value after a rejected write); the Kind of a "
      "Read's response is the parameter's kind. A frame rejected by the E2E checks gets no answer.")
    w("* Heartbeat states: BootUp 0, Stopped 4 (FAULT), Operational 5 (RUN), PreOperational 127 "
      "(INIT, IDLE).")
    w("* Status.Tick counts control ticks; Diagnostics page 3 TxFrames counts the frames the ECU "
      "sent, for loss accounting.")
    w("")
    _frame_loss(w)
    # ---- messages
    w("## Messages")
    w("")
    for m in db.messages:
        w(f"### {m.name}")
        w("")
        w(f"Id 0x{m.frame_id:03X} − 1 + node ({_idrange(m)}), {m.length} byte{'s' if m.length != 1 else ''}, "
          f"{', '.join(m.senders)} → {', '.join(sorted({r for s in m.signals for r in s.receivers}))}, "
          f"{_period(m)}" + (", E2E protected" if _dbc.is_e2e(m) else "") + ".")
        if _comment(m):
            w("")
            w(_comment(m))
        w("")
        w("| Signal | Bits | Type | Unit | Scale | Offset | Range | Values | Present when | Description |")
        w("|---|---|---|---|---|---|---|---|---|---|")
        for s in _ordered(m):
            w(f"| {s.name} | {_bits(s)} | {_type(s)} | {_esc(s.unit)} | {_num(s.scale)} | "
              f"{_num(s.offset)} | {_range(s)} | {_esc(_values(s))} | {_esc(_mux(m, s))} | {_comment(s)} |")
        w("")
    # ---- parameter table
    w("## Parameter ids")
    w("")
    w("The VAL_ table of ParamRequest.ParamId (the firmware's parameter table, in order). The kind "
      "of each parameter is not in the DBC: a Read's ParamResponse gives it.")
    w("")
    w("| Id | Name | Id | Name | Id | Name |")
    w("|---|---|---|---|---|---|")
    items = sorted(_dbc.param_table(db).items())
    rows = (len(items) + 2) // 3
    for i in range(rows):
        cells = []
        for j in range(3):
            k = i + j * rows
            cells += [str(items[k][0]), f"`{items[k][1]}`"] if k < len(items) else ["", ""]
        w("| " + " | ".join(cells) + " |")
    w("")
    # ---- bus load
    w("## Bus load")
    w("")
    w(f"At {br // 1000} kbit/s, with worst-case bit stuffing: a standard data frame of DLC bytes takes "
      "47 + 8·DLC bits (including the 3-bit intermission) plus floor((34 + 8·DLC − 1) / 4) stuff bits. "
      f"Periods are the DBC's GenMsgCycleTime (Diagnostics: {_diag_pages(db)} pages every 1000 ms, i.e. one "
      f"frame per {1000 / _diag_pages(db):.1f} ms on average, which the DBC's whole milliseconds round to "
      f"{_dbc.cycle_ms(db.get_message_by_name('Diagnostics')):g} ms); event messages (Reference, Setpoint, ParamRequest, ParamResponse) are not "
      "in the periodic load.")
    w("")
    tab = busload.load_table(db, br)
    _load_rows(w, tab, br)
    ecu = tab.percent(_dbc.ECU)
    master = tab.percent(_dbc.MASTER)
    w("")
    w(f"* ECU transmit at the defaults: **{tab.bits_per_s(_dbc.ECU) / 1000:.2f} kbit/s = {_pct(ecu)}** "
      f"of the bus (budget {busload.ECU_BUDGET_PERCENT:g} %: "
      f"{'met' if ecu <= busload.ECU_BUDGET_PERCENT else 'EXCEEDED'}).")
    w(f"* Master default traffic (Command keep-alive): {tab.bits_per_s(_dbc.MASTER) / 1000:.2f} kbit/s = "
      f"{_pct(master)}.")
    w(f"* Total for one node: **{_pct(tab.percent())}**; the bus carries "
      f"{int(100 // tab.percent()) if tab.percent() else 0} such nodes below 100 %.")
    req = db.get_message_by_name("ParamRequest")
    resp = db.get_message_by_name("ParamResponse")
    pair = busload.frame_bits(req.length) + busload.frame_bits(resp.length)
    w(f"* One parameter request and its response: {pair} bits ({pair / br * 1e6:.0f} µs of bus time).")
    w("")
    w("### At the maximum telemetry rate")
    w("")
    w(f"All telemetry periods at 1 ms ({', '.join(busload.TELEMETRY)}; the other messages at their "
      "defaults):")
    w("")
    tmax = busload.load_table(db, br, busload.telemetry_periods(1.0))
    _load_rows(w, tmax, br)
    w("")
    ecu_max = tmax.percent(_dbc.ECU)
    w(f"* ECU transmit: **{tmax.bits_per_s(_dbc.ECU) / 1000:.1f} kbit/s = {_pct(ecu_max)}**, total "
      f"{_pct(tmax.percent())}" + (": more than the bus can carry." if tmax.percent() > 100 else "."))
    best = None
    for p in range(1, 1001):
        t = busload.load_table(db, br, busload.telemetry_periods(float(p)))
        if t.percent(_dbc.ECU) <= busload.ECU_BUDGET_PERCENT:
            best = (p, t.percent(_dbc.ECU), t.percent())
            break
    if best:
        w(f"* The shortest common telemetry period within the {busload.ECU_BUDGET_PERCENT:g} % ECU budget is "
          f"{best[0]} ms (ECU {_pct(best[1])}, total {_pct(best[2])}).")
    for p in range(1, 1001):
        t = busload.load_table(db, br, busload.telemetry_periods(float(p)))
        if t.percent() <= 100.0:
            w(f"* The shortest one that fits the bus at all (total ≤ 100 %) is {p} ms "
              f"(total {_pct(t.percent())}).")
            break
    w("")
    return "\n".join(out)


def _diag_pages(db) -> int:
    page = db.get_message_by_name("Diagnostics").get_signal_by_name("Page")
    return int(page.maximum) + 1


def _e2e_after_loss(k: int) -> str:
    """What the ECU's alive-counter check does with the frame after k lost master frames in a row
    (the rule above: accepted when the counter advanced by 1..3 mod 15)."""
    delta = (k + 1) % 15
    if 1 <= delta <= 3:
        return "accepted: the loss is invisible to the counter" if k else "accepted (nothing lost)"
    return ("rejected as repeated (RejectedCounter + 1), the next one accepted" if delta == 0
            else "rejected as stale (RejectedCounter + 1), the next one accepted")


def _frame_loss(w) -> None:
    w("## Frame loss")
    w("")
    w("The ECU counts a master frame that never reached it where it was lost, not by its alive counter:")
    w("")
    w("* **Diagnostics page 4 RxDropped** counts the frames the ECU's CAN driver or kernel dropped before "
      "the ECU could read them: on Linux (the virtual ECU) the drop count of its receiving socket "
      "(SO_RXQ_OVFL with every read, SO_MEMINFO once per Diagnostics period), on a microcontroller the "
      "receive FIFO overruns. On SocketCAN these are frames that passed the node's kernel filters "
      "(master frames); on udp_multicast, datagrams of any sender on the group (the ECU filters "
      "afterwards). `assg-monitor` shows them on its line \"ECU rx\", the virtual ECU's `--metrics` as "
      "`can_rx_dropped`.")
    w("* **Diagnostics page 5** gives the controller's side on a microcontroller: its error counters Tec "
      "and Rec (ErrCountsValid 1), the bus-off entries (BusOffs; the controller recovers by itself) and the "
      "frames the driver refused to queue (TxDropped), beside the clock the board started on (ClockSource, "
      "ClockFail). `assg-monitor` shows them on its line \"ECU link\". The virtual ECU has no controller and "
      "no clock tree: ErrCountsValid 0, ClockSource 3.")
    w("* **Diagnostics page 6** counts the controller's error events: failed transmissions (TxErrors), bus "
      "errors with the last error code, and the entries into error-warning and error-passive "
      "(ErrDetailValid 1 where the driver counts them). `assg-monitor` shows them on its line \"ECU errors\".")
    w("* The virtual ECU asks for a 2 MiB receive buffer with SO_RCVBUFFORCE (root), which the kernel "
      "doubles to 4 MiB: about 5,000 queued frames (about 830 bytes each), 0.55 s of a full 1 Mbit/s bus "
      "(about 9,000 frames/s) that the ECU may be late in reading before the kernel drops one. Without "
      "CAP_NET_ADMIN the grant is capped by net.core.rmem_max (stock 212,992: 425,984 bytes, about 500 "
      "frames, 55 ms); the ECU prints what it was granted when it starts (`--can-rcvbuf` sets the request).")
    w("* The alive counter (4 bits, 0..14) sees a gap only modulo 15. After k master frames lost in a "
      "row, the counter of the next one has advanced by (k + 1) mod 15:")
    w("")
    w("| Frames lost in a row (k) | The next frame |")
    w("|---|---|")
    for k, label in ((1, "1"), (2, "2"), (3, "3"), (13, "13"), (14, "14"), (15, "15"), (16, "16"),
                     (17, "17"), (18, "18"), (518, "518"), (1713, "1,713"), (16000, "16,000")):
        w(f"| {label} | {_e2e_after_loss(k)} |")
    w("")
    w("  So RejectedCounter counts gaps, not lost frames (a burst of 518 frames counts 1, and the frame "
      "after the gap is discarded too), and it misses every burst of k ≡ 0, 1 or 2 (mod 15) frames: "
      "1 or 2 frames, 15..17, 30..32, 1,710..1,712 and so on, three burst lengths in fifteen. "
      "RxDropped gives the number; the counter guards against replayed and stale frames.")
    w("* A master that is silent for longer than `can.master_timeout_ms` in RUN stops the ECU "
      "(FAULT MasterTimeout), however many frames were lost.")
    w("")


def _load_rows(w, tab: busload.LoadTable, br: int) -> None:
    w("| Message | Sender | DLC | Bits/frame | Period | Frames/s | bit/s | % of bus |")
    w("|---|---|---|---|---|---|---|---|")
    for r in tab.rows:
        w(f"| {r.name} | {r.sender} | {r.dlc} | {r.bits} | {_num(r.period_ms)} ms | {_num(round(r.frames_per_s, 3))} "
          f"| {_num(round(r.bits_per_s, 1))} | {_pct(r.percent(br))} |")


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="candoc", description="Write docs/can.md from the DBC.")
    p.add_argument("dbc", nargs="?", help="DBC (default $ASSG_DBC or the package's copy)")
    p.add_argument("-o", "--output", help="write here instead of stdout")
    args = p.parse_args(argv)
    path = _dbc.dbc_path(args.dbc)
    text = render(_dbc.load_db(path), global_comment(path))
    if args.output:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
