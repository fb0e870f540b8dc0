"""assg-log: record the bus to log files (docs/tools.md).

  assg-log run.blf                         until Ctrl-C
  assg-log run.asc run.log --duration 10   several formats at once
  assg-log run.blf --decoded run.csv       plus the cantools-decoded signal CSV

The format follows the suffix through python-can's ``can.Logger``: .blf,
.asc, .log (candump -L), .csv (python-can's CSV), .trc, .txt, and .gz of the
text ones.  ``--decoded`` writes one row per frame with one column per DBC
signal (assg_tools.can.decode).  Progress and frame rates go to stderr.  A
receive error (a malformed udp_multicast datagram, for instance) is counted and
reported instead of ending the recording.

Exit status: 0 done; 2 usage; 4 the bus could not be opened or failed, or two ECUs
answer as one node (their Status Ticks interleave: nodecheck), which ends the
recording (the logs keep what came before).  Errors are one line on stderr.
"""

from __future__ import annotations

import argparse
import copy
import os
import signal
import sys
import threading
import time
from collections import Counter
from typing import Sequence

import can
from can.util import channel2int

from . import busopt, nodecheck
from . import dbc as _dbc
from .decode import DecodedCsvWriter, ErrorCounter

PROG = "assg-log"


class ChannelGuard(can.Listener):
    """Hands frames to a python-can writer with a channel it can store: .blf/.asc/
    .trc take the channel number from the trailing digits of the channel name, and a
    name such as a virtual bus's "run-20260101" overflows the BLF field; such a
    channel becomes None (the writer's default channel)."""

    def __init__(self, writer: can.Listener) -> None:
        self.writer = writer

    def on_message_received(self, msg: can.Message) -> None:
        ch = channel2int(msg.channel) if msg.channel is not None else None
        if msg.channel is not None and (ch is None or not 0 <= ch <= 254) and not isinstance(
                self.writer, can.CanutilsLogWriter):
            msg = copy.copy(msg)
            msg.channel = None
        self.writer.on_message_received(msg)

    def stop(self) -> None:
        self.writer.stop()


class RateCounter(can.Listener):
    """Frame counts by message name (unknown ids by hex id) and in total; it also watches the
    Status Ticks of every node (nodecheck): ``conflict`` tells two ECUs answering as one node."""

    def __init__(self, ids: _dbc.IdMap | None) -> None:
        self.ids = ids
        self.total = 0
        self.by_name: Counter[str] = Counter()
        self._lock = threading.Lock()
        self.ticks = nodecheck.TickWatch()
        self.conflict: str | None = None

    def on_message_received(self, msg: can.Message) -> None:
        f = self.ids.lookup(msg.arbitration_id, msg.is_extended_id) if self.ids else None
        if f is None:
            key = f"0x{msg.arbitration_id:X}"
        else:
            key = f.name if f.node == 1 else f"{f.name}@{f.node}"
            if f.name == "Status" and not msg.is_error_frame and not msg.is_remote_frame:
                try:
                    tick = int(f.message.decode(bytes(msg.data), decode_choices=False)["Tick"])
                except Exception:  # a malformed Status: the decoded CSV shows it
                    tick = None
                if tick is not None:
                    self.conflict = self.conflict or self.ticks.add(f.node, tick)
        with self._lock:
            self.total += 1
            self.by_name[key] += 1

    def snapshot(self) -> tuple[int, Counter[str]]:
        with self._lock:
            return self.total, Counter(self.by_name)

    def stop(self) -> None:
        pass


def build_parser() -> argparse.ArgumentParser:
    p = busopt.ArgumentParser(prog=PROG, description="Record the CAN bus to log files.")
    p.add_argument("outputs", nargs="*", metavar="FILE",
                   help="log file(s); the suffix picks the format: .blf .asc .log .csv .trc (.gz)")
    p.add_argument("--decoded", metavar="CSV", help="also write the cantools-decoded signals, one row per frame")
    p.add_argument("--duration", type=busopt.nonnegative, default=0.0, help="stop after S seconds (default: Ctrl-C)")
    p.add_argument("--frames", type=busopt.count, default=0, help="stop after N frames")
    p.add_argument("--progress", type=busopt.nonnegative, default=1.0, help="progress line every S seconds (0: none)")
    p.add_argument("-q", "--quiet", action="store_true", help="only the final summary")
    busopt.add_bus_arguments(p, node=False)
    p.add_argument("--node", type=busopt.node_arg, action="append",
                   help="decoded CSV: only this node (repeatable; default every node 1..31; the log files "
                        "always get every frame)")
    return p


def _rates_line(dt: float, total: int, d_total: int, by: Counter[str], d_by: Counter[str], errors: int) -> str:
    top = ", ".join(f"{k} {v / dt:.0f}/s" for k, v in d_by.most_common(6))
    err = f", {errors} receive errors" if errors else ""
    return f"{PROG}: {total} frames, {d_total / dt:.0f} frames/s ({top}){err}"


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not args.outputs and not args.decoded:
        print(f"{PROG}: error: give a log FILE and/or --decoded CSV", file=sys.stderr)
        return 2
    try:
        db = _dbc.load_db(args.dbc)
    except (_dbc.DbcError, OSError) as e:
        if args.decoded:
            print(f"{PROG}: error: {e}", file=sys.stderr)
            return 2
        db = None
    try:
        bus = busopt.bus_from_args(args)
    except Exception as e:
        print(busopt.open_error(PROG, args, e), file=sys.stderr)
        return 4
    busopt.enlarge_receive_buffer(bus)  # a recorder must not lose frames when the machine stalls it
    writers: list = []
    try:
        for path in args.outputs:
            writers.append(ChannelGuard(can.Logger(path)))
        if args.decoded:
            assert db is not None
            writers.append(DecodedCsvWriter(args.decoded, db, args.node))
    except (ValueError, OSError) as e:
        for w in writers:
            w.stop()
        bus.shutdown()
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2

    rates = RateCounter(_dbc.IdMap(db) if db is not None else None)
    errors = ErrorCounter(report=lambda e: print(f"{PROG}: receive error (counted, recording goes on): "
                                                 f"{type(e).__name__}: {e}", file=sys.stderr))
    stop = threading.Event()
    old = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, lambda *_: stop.set())
    tty = sys.stderr.isatty()
    t0 = time.monotonic()
    notifier = can.Notifier(bus, [rates, errors, *writers], timeout=0.1)
    err = None
    try:
        last_t, last_total, last_by = t0, 0, Counter()
        while not stop.is_set():
            now = time.monotonic()
            if args.duration and now - t0 >= args.duration:
                break
            if args.frames and rates.total >= args.frames:
                break
            if errors.fatal is not None:
                err = f"the bus keeps failing: {errors.fatal}"
                break
            if rates.conflict is not None:
                err = rates.conflict
                break
            wait = 0.05
            if args.duration:
                wait = min(wait, max(0.0, args.duration - (now - t0)))
            stop.wait(wait)
            now = time.monotonic()
            if not args.quiet and args.progress > 0 and now - last_t >= args.progress:
                total, by = rates.snapshot()
                line = _rates_line(now - last_t, total, total - last_total, by, by - last_by, errors.errors)
                if tty:
                    sys.stderr.write("\r\x1b[K" + line[: os.get_terminal_size(2).columns - 1])
                else:
                    sys.stderr.write(line + "\n")
                sys.stderr.flush()
                last_t, last_total, last_by = now, total, by
    finally:
        notifier.stop()   # stops (closes) the writers too
        dropped = busopt.socket_drops(bus)
        bus.shutdown()
        for sig, h in old.items():
            signal.signal(sig, h)
    dt = time.monotonic() - t0
    if tty and not args.quiet:
        sys.stderr.write("\n")
    outs = ", ".join(list(args.outputs) + ([f"{args.decoded} (decoded)"] if args.decoded else []))
    if err is not None:  # one line: the error, then what the logs hold
        print(f"{PROG}: error: {err}; recording stopped: {rates.total} frames in {dt:.1f} s to {outs}",
              file=sys.stderr)
        return 4
    print(f"{PROG}: {rates.total} frames in {dt:.1f} s to {outs}; {errors.errors} receive errors"
          + (f" (last: {errors.last})" if errors.last else "")
          + (f"; {dropped} frames dropped by the kernel (this tool's socket queue was full): the log is "
             f"incomplete" if dropped else ""), file=sys.stderr)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
