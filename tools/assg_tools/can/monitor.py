"""assg-monitor: a live decoded view of one ECU and of the bus (docs/tools.md).

  assg-monitor                        refreshes 4 times a second until Ctrl-C
  assg-monitor --once                 listen --window s (default 1.5), print one view, exit
  assg-monitor --duration 10 --plain  10 s, plain text (no screen control)

It only listens (it sends nothing, so it keeps nothing alive).  The bus load is
that of every observed frame, worst-case stuffing (busload.frame_bits), in a
1 s window, as a percentage of --bitrate (default: the DBC's 500 kbit/s).  Loss:
the frames received from the ECU against the increase of its Diagnostics
TxFrames between two page-3 frames.  ECU rx: the frames the ECU's driver or
kernel dropped before the ECU could read them (Diagnostics page 4 RxDropped;
master frames can be among them), its receive errors and the CAN
controller's state.

Exit status: 0; 1 with --once when nothing came from the node; 2 usage; 4 the bus
could not be opened, or two ECUs answer as the node (their Status Ticks
interleave: nodecheck), which ends the view.  Errors are one line on stderr.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from collections import Counter
from typing import Any, Sequence

import can

from . import busload, busopt, nodecheck
from . import dbc as _dbc
from .decode import ErrorCounter

PROG = "assg-monitor"


class MonitorState(can.Listener):
    """What the view shows, updated from the Notifier thread."""

    def __init__(self, db, node: int, window: float = 1.0) -> None:
        self.db = db
        self.node = node
        self.ids = _dbc.IdMap(db)
        self.meter = busload.LoadMeter(window)
        self.node_meter = busload.LoadMeter(window)
        self.lock = threading.Lock()
        self.latest: dict[str, tuple[float, dict[str, Any]]] = {}
        self.diag: dict[int, dict[str, Any]] = {}
        self.counts: Counter[str] = Counter()
        self.window_counts: list[tuple[float, str]] = []
        self.total = 0
        self.from_node = 0
        self.others = 0
        self.rx_from_ecu = 0            # ECU frames of this node
        self._tx_mark: tuple[int, int] | None = None   # (TxFrames, rx_from_ecu) at the last page 3
        self.loss: tuple[int, int] | None = None       # (sent, received) between two page-3 frames
        self.tick_rate: float | None = None
        self._tick_mark: tuple[float, int] | None = None
        self.ticks = nodecheck.TickWatch()
        self.conflict: str | None = None   # two ECUs answer as this node
        self.t0 = time.monotonic()

    def on_message_received(self, msg: can.Message) -> None:
        now = time.monotonic()
        self.meter.add(len(msg.data), msg.is_extended_id, now)
        f = self.ids.lookup(msg.arbitration_id, msg.is_extended_id)
        with self.lock:
            self.total += 1
            if f is None or f.node != self.node:
                self.others += 1
                return
            self.from_node += 1
            self.node_meter.add(len(msg.data), False, now)
            name = f.name
            self.counts[name] += 1
            self.window_counts.append((now, name))
            if _dbc.ECU in f.message.senders:
                self.rx_from_ecu += 1
            try:
                sig = f.message.decode(bytes(msg.data), decode_choices=True, scaling=True)
            except Exception:
                self.counts["(undecodable)"] += 1
                return
            self.latest[name] = (now, sig)
            if name == "Diagnostics":
                page = int(sig["Page"])
                self.diag[page] = sig
                if page == 3:
                    tx = int(sig["TxFrames"])
                    if self._tx_mark is not None and tx >= self._tx_mark[0]:
                        self.loss = (tx - self._tx_mark[0], self.rx_from_ecu - self._tx_mark[1])
                    self._tx_mark = (tx, self.rx_from_ecu)
            elif name == "Status":
                tick = int(sig["Tick"])
                self.conflict = self.conflict or self.ticks.add(self.node, tick)
                if self._tick_mark is not None and now > self._tick_mark[0] + 0.5:
                    self.tick_rate = (tick - self._tick_mark[1]) / (now - self._tick_mark[0])
                    self._tick_mark = (now, tick)
                elif self._tick_mark is None:
                    self._tick_mark = (now, tick)

    def stop(self) -> None:
        pass

    def rates(self, now: float, window: float = 1.0) -> Counter[str]:
        with self.lock:
            self.window_counts = [(t, n) for t, n in self.window_counts if t > now - window]
            c = Counter(n for _, n in self.window_counts)
        span = min(window, max(now - self.t0, 1e-3))
        return Counter({k: v / span for k, v in c.items()})


def _age(now: float, entry: tuple[float, dict] | None) -> str:
    if entry is None:
        return "  (none yet)"
    age = now - entry[0]
    return f"  ({age:.1f} s old)" if age > 1.0 else ""


def _f(sig: dict | None, key: str, fmt: str = "{:.2f}") -> str:
    if not sig or key not in sig:
        return "-"
    v = sig[key]
    try:
        return fmt.format(v)
    except (ValueError, TypeError):
        return str(v)


def render(state: MonitorState, bitrate: int, bus_desc: str = "", errors: int = 0) -> str:
    now = time.monotonic()
    with state.lock:
        latest = dict(state.latest)
        diag = {k: dict(v) for k, v in state.diag.items()}
        loss = state.loss
        tick_rate = state.tick_rate
        total, from_node, others = state.total, state.from_node, state.others
    g = lambda n: latest.get(n, (0.0, None))[1]  # noqa: E731
    st, tf = g("Status"), g("TelemetryFast")
    gains, sl, pr, ps, hb = g("ControlGains"), g("ControlSliding"), g("ControlPredictor"), g("Pressures"), g("Heartbeat")
    lines = [f"assg-monitor  node {state.node}  {bus_desc}  t={now - state.t0:.1f} s"]
    if st:
        lines.append(f"State      {str(st['Mode']).upper():6s} controller {st['Controller']}  reference "
                     f"{st['RefShape']}  fault {st['Fault']}  sensor {'valid' if st['SensorValid'] else 'INVALID'}"
                     f"  master {'alive' if st['MasterAlive'] else 'NOT alive'}"
                     f"{'  REFERENCE LIMITED (joining the shape)' if st.get('RefLimited') else ''}"
                     f"{_age(now, latest.get('Status'))}")
        rate = f" ({tick_rate:.0f} ticks/s)" if tick_rate else ""
        lines.append(f"Tick       {st['Tick']}{rate}   heartbeat {hb['State'] if hb else '-'}")
    else:
        lines.append("State      no Status from this node yet")
    lines.append(f"Position   reference {_f(tf, 'Reference')} mm  position {_f(tf, 'Position')} mm  "
                 f"error {_f(tf, 'Error', '{:+.3f}')} mm  motor {_f(tf, 'MotorCmd', '{:.1f}')} rpm"
                 f"{_age(now, latest.get('TelemetryFast'))}")
    lines.append(f"Controller kp {_f(gains, 'Kp', '{:.4g}')}  ki {_f(gains, 'Ki', '{:.4g}')}  kd "
                 f"{_f(sl, 'Kd', '{:.4g}')}  S {_f(sl, 'Sliding', '{:.4g}')}  delta {_f(pr, 'Delta', '{:.4g}')}"
                 f"  prediction {_f(pr, 'Prediction', '{:.2f}')} mm")
    lines.append(f"Pressures  head {_f(ps, 'HeadSide')} bar  rod {_f(ps, 'RodSide')} bar  load "
                 f"{_f(ps, 'LoadForce', '{:.1f}')} N")
    d0, d1, d2, d3, d4, d5, d6, d7, d8, d9 = (diag.get(i) for i in range(10))
    lines.append(f"Limiter    ticks limited {_f(d7, 'RefLimitedTicks', '{}')}  this shape "
                 f"{_f(d7, 'RefShapeLimited', '{}')}0 ms  worst distance from the shape {_f(d7, 'RefWorst', '{:.2f}')} mm"
                 f"  window {_f(d8, 'WindowLo', '{:g}')}..{_f(d8, 'WindowHi', '{:g}')} mm")
    if d8 and d8.get("RejectSource") not in (None, 0, "None"):
        lines.append(f"Refused    last: {d8['RejectSource']} ({d8['RejectReason']}"
                     + (f", param {d8['RejectParam']}" if d8.get("RejectSource") in (4, "ParamRequest") else "")
                     + ")")
    lines.append(f"Rejected   length {_f(d0, 'RejectedLength', '{}')}  crc {_f(d0, 'RejectedCrc', '{}')}  "
                 f"counter {_f(d0, 'RejectedCounter', '{}')}  range {_f(d1, 'RejectedRange', '{}')}  "
                 f"state {_f(d1, 'RejectedState', '{}')}  format {_f(d1, 'RejectedFormat', '{}')}")
    losss = "-"
    if loss and loss[0] > 0:
        losss = f"{100.0 * max(0, loss[0] - loss[1]) / loss[0]:.1f} % ({loss[1]}/{loss[0]} frames)"
    lines.append(f"ECU        overruns {_f(d2, 'Overruns', '{}')}  master timeouts {_f(d2, 'MasterTimeouts', '{}')}"
                 f"  tx frames {_f(d3, 'TxFrames', '{}')}  tx failed {_f(d3, 'TxFailed', '{}')}  loss {losss}")
    lines.append(render_rx(d4))
    lines.append(render_link(d5))
    lines.append(render_errors(d6))
    lines.append(render_store(d9))
    bps, fps = state.meter.rate(now)
    nbps, _ = state.node_meter.rate(now)
    lines.append(f"Bus load   {bps / 1000:.1f} kbit/s = {100 * bps / bitrate:.1f} % of {bitrate / 1000:g} kbit/s, "
                 f"{fps:.0f} frames/s (node {state.node}: {100 * nbps / bitrate:.1f} %; worst-case stuffing, 1 s)")
    r = state.rates(now)
    lines.append("Rates      " + (", ".join(f"{k} {v:.0f}/s" for k, v in sorted(r.items())) or "-"))
    lines.append(f"Frames     {total} seen, {from_node} of node {state.node}, {others} other"
                 + (f", {errors} receive errors" if errors else ""))
    return "\n".join(lines)


LINK_STATES = {0: "error-active", 1: "ERROR-PASSIVE", 2: "BUS-OFF", 3: "not measured"}


def render_rx(d4: dict | None) -> str:
    """The ECU's receive side (Diagnostics page 4): a kernel or driver drop is never silent."""
    if not d4:
        return "ECU rx     dropped - (no Diagnostics page 4 yet)"
    dropped = int(d4["RxDropped"])
    state = LINK_STATES.get(int(d4["LinkState"]), str(d4["LinkState"]))
    warn = "  LOST FRAMES: the ECU's receive queue overflowed" if dropped else ""
    return f"ECU rx     dropped before read {dropped}  errors {int(d4['RxErrors'])}  link {state}{warn}"


def render_store(d9: dict | None) -> str:
    """The parameter store at start-up and why the ECU started (Diagnostics page 9): a page that
    fell back to its defaults is never silent."""
    if not d9:
        return "ECU store  - (no Diagnostics page 9 yet)"
    failed = int(d9["StoreFailedPages"])
    pages = ",".join(str(i) for i in range(8) if failed >> i & 1) or "none"
    line = (f"ECU store  pages on defaults {pages} (read errors {int(d9['StoreIoErrors'])}, crc "
            f"{int(d9['StoreCrcErrors'])}, foreign {int(d9['StoreForeign'])}, invalid {int(d9['StoreInvalid'])})")
    if int(d9["StoreStatsValid"]):
        line += f"  bad records {int(d9['StoreBadRecords'])}  flash errors {int(d9['StoreFlashErrors'])}"
    line += f"  last save failed {int(d9['SaveIoErrors'])}  reset {d9['ResetCause']}"
    if failed:
        line += "  SAVED PARAMETERS LOST: defaults in effect"
    return line


CLOCK_SOURCES = {0: "nominal", 1: "FALLBACK (internal oscillator, full speed)",
                 2: "FALLBACK (internal oscillator, reduced speed)", 3: "not measured"}
CLOCK_FAILS = ((1, "crystal did not start"), (2, "PLL did not lock"), (4, "switch to PLL failed"))


def render_link(d5: dict | None) -> str:
    """The CAN controller's error counters and the ECU's clock (Diagnostics page 5)."""
    if not d5:
        return "ECU link   - (no Diagnostics page 5 yet)"
    if int(d5["ErrCountsValid"]):
        counters = f"tec {int(d5['Tec'])}  rec {int(d5['Rec'])}"
    else:
        counters = "tec/rec not measured"
    src = int(d5["ClockSource"])
    clock = CLOCK_SOURCES.get(src, str(src))
    why = [t for bit, t in CLOCK_FAILS if int(d5["ClockFail"]) & bit]
    if why:
        clock += ": " + ", ".join(why)
    return (f"ECU link   {counters}  bus-offs {int(d5['BusOffs'])}  tx dropped {int(d5['TxDropped'])}"
            f"  clock {clock}")


LAST_ERRORS = ("none", "stuff", "form", "ack", "bit recessive", "bit dominant", "CRC", "set by software")


def render_errors(d6: dict | None) -> str:
    """The CAN controller's error events (Diagnostics page 6)."""
    if not d6:
        return "ECU errors - (no Diagnostics page 6 yet)"
    tx = f"ECU errors tx errors {int(d6['TxErrors'])}"
    if not int(d6["ErrDetailValid"]):
        return tx + "  bus errors not measured"
    lec = int(d6["LastErrorCode"])
    return (f"{tx}  bus errors {int(d6['BusErrors'])} (last {LAST_ERRORS[lec & 7]})  "
            f"warning entries {int(d6['WarningEntries'])}  passive entries {int(d6['PassiveEntries'])}")


def build_parser() -> argparse.ArgumentParser:
    p = busopt.ArgumentParser(prog=PROG, description="Live decoded view of an assg ECU and the bus load.")
    busopt.add_bus_arguments(p)
    p.add_argument("--once", action="store_true", help="listen --window s, print one view and exit")
    p.add_argument("--window", type=busopt.positive, default=1.5, help="listening time of --once in s (default 1.5)")
    p.add_argument("--duration", type=busopt.nonnegative, default=0.0, help="run S s, then exit (default: until Ctrl-C)")
    p.add_argument("--refresh", type=busopt.positive, default=0.25, help="refresh period in s (default 0.25)")
    p.add_argument("--plain", action="store_true", help="no screen control (default when stdout is no terminal)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    return busopt.run_cli(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    try:
        db = _dbc.load_db(args.dbc)
    except (_dbc.DbcError, OSError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    bitrate = args.bitrate or busload.db_bitrate(db)
    try:
        bus = busopt.bus_from_args(args)
    except Exception as e:
        print(busopt.open_error(PROG, args, e), file=sys.stderr)
        return 4
    desc = busopt.describe(bus)
    state = MonitorState(db, args.node)
    errors = ErrorCounter()
    notifier = can.Notifier(bus, [state, errors], timeout=0.1)
    stop = threading.Event()
    old = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, lambda *_: stop.set())
    live = sys.stdout.isatty() and not args.plain and not args.once
    t0 = time.monotonic()
    rc = 0
    try:
        if args.once:
            deadline = time.monotonic() + args.window
            while not stop.is_set() and state.conflict is None and time.monotonic() < deadline:
                stop.wait(min(0.05, max(0.0, deadline - time.monotonic())))
            if state.conflict is not None:
                print(f"{PROG}: error: {state.conflict}", file=sys.stderr)
                return 4
            print(render(state, bitrate, desc, errors.errors))
            if state.from_node == 0:
                print(f"{PROG}: nothing from node {args.node} in {args.window:g} s", file=sys.stderr)
                rc = 1
        else:
            while not stop.is_set():
                if state.conflict is not None:
                    print(f"{PROG}: error: {state.conflict}", file=sys.stderr)
                    return 4
                text = render(state, bitrate, desc, errors.errors)
                if live:
                    sys.stdout.write("\x1b[H\x1b[2J" + text + "\n")
                else:
                    sys.stdout.write(text + "\n\n")
                sys.stdout.flush()
                if args.duration and time.monotonic() - t0 >= args.duration:
                    break
                stop.wait(args.refresh)
    finally:
        notifier.stop()
        bus.shutdown()
        for sig, h in old.items():
            signal.signal(sig, h)
    return rc


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
