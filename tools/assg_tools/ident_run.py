"""The ECU side of ``assg-ident --run`` (docs/identification_ecu.md): run the identification
experiment on a running ECU over CAN, record it, and hand the log to the offline fit.

  python -m assg_tools.ident_run -i udp_multicast -c 239.74.163.2 --log ident.blf --out params/my_plant.ini

What it does, in this order (every changed parameter is put back at the end, even after an error):
  1. the ECU must be in IDLE (not RUN: the experiment moves the axis; not FAULT);
  2. the identification chirp (ref.ident_*: --offset, --amplitude, --f0, --f1, --duration) is
     written to the reference page; the ECU's checks refuse a chirp outside the reference
     window or one that needs more than 90 % of ref.v_max_mm_s / ref.a_max_mm_s2, with the reason;
  3. the telemetry rates: can.telem_fast_ms (TelemetryFast: Reference, Position, Error, MotorCmd) to
     --rate-ms (default 1 ms, the control period) and can.telem_ctl_ms (Pressures and the three
     Control frames) to --ctl-rate-ms (default 10 ms: 187 kbit/s in all with worst-case stuffing);
  4. the conservative controller (--controller, default PID: its page's gains times --gain-scale,
     0.5, for the run) is selected, RUN with HOLD, then
     the Ident shape; the ECU is kept alive for the sweep plus --settle s, then disabled;
  5. the frames of the whole run are written by python-can's Logger (the logger's code,
     assg-log) to --log (BLF, ASC, CSV or MF4 by the extension);
  6. the fit (assg_tools.ident, the offline part of issue 21) reads the log and writes --out.

Exit status: 0 done; 1 the ECU refused (the reason on stderr) or faulted; 2 usage; 3 timeout;
4 bus error; 5 the fit is not available or refused the log.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Sequence

import can

from .can import busopt, param_load
from .can.ecu import Ecu, EcuError, EcuRejected, EcuTimeout
from .can.log import ChannelGuard

PROG = "assg-ident --run"
#: the PID gains of the experiment, times the page's: the committed PID (tuned on the Table 3 plant)
#: rings by +-13 mm on a 2.5x heavier plant with a 3 ms delay (tests/python/test_ident_run.py)
GAIN_SCALE = 0.5
EXIT_OK, EXIT_REJECTED, EXIT_USAGE, EXIT_TIMEOUT, EXIT_BUS, EXIT_FIT = 0, 1, 2, 3, 4, 5


def build_parser() -> argparse.ArgumentParser:
    p = busopt.ArgumentParser(prog=PROG, description="Run the identification experiment on an ECU, log it, fit it.")
    busopt.add_bus_arguments(p)
    p.add_argument("-t", "--timeout", type=busopt.positive, default=2.0, help="answer timeout in s (default 2)")
    p.add_argument("--log", help="the recording (.blf, .asc, .csv, .mf4; default: the --out file's name with .blf)")
    p.add_argument("--out", help="the plant file the fit writes (params/my_plant.ini); without it: only the log")
    p.add_argument("--controller", default="PID", help="the conservative controller (default PID)")
    p.add_argument("--gain-scale", type=busopt.positive, default=GAIN_SCALE,
                   help=f"with PID: its kp, ki and kd times this for the run (default {GAIN_SCALE:g})")
    p.add_argument("--offset", type=float, default=250.0, help="working point [mm] (default 250)")
    p.add_argument("--amplitude", type=busopt.positive, default=2.0, help="chirp amplitude [mm] (default 2)")
    p.add_argument("--f0", type=busopt.positive, default=0.2, help="start frequency [Hz] (default 0.2)")
    p.add_argument("--f1", type=busopt.positive, default=4.0, help="end frequency [Hz] (default 4)")
    p.add_argument("--duration", type=busopt.positive, default=30.0, help="sweep length [s] (default 30)")
    p.add_argument("--settle", type=busopt.nonnegative, default=1.0, help="s in RUN after the sweep (default 1)")
    p.add_argument("--rate-ms", type=int, default=1, help="TelemetryFast period during the run [ms] (default 1)")
    p.add_argument("--ctl-rate-ms", type=int, default=10,
                   help="Pressures and Control* period during the run [ms] (default 10)")
    return p


def experiment(ecu: Ecu, notifier: can.Notifier, args: argparse.Namespace) -> None:
    """Steps 1-5 of the module doc; raises EcuError (EcuRejected: the ECU said no)."""
    st = ecu.status(timeout=args.timeout * 5)
    if st.mode != "Idle":
        raise EcuRejected(f"the experiment starts from IDLE; the ECU is in {st.mode}"
                          + (f" ({st.fault}): 'assg-ctl reset' first" if st.mode == "Fault" else ""), "State")
    writes = [("ref.ident_offset_mm", args.offset), ("ref.ident_amplitude_mm", args.amplitude),
              ("ref.ident_f0_hz", args.f0), ("ref.ident_f1_hz", args.f1),
              ("ref.ident_duration_s", args.duration),
              ("can.telem_fast_ms", args.rate_ms), ("can.telem_ctl_ms", args.ctl_rate_ms)]
    # the reference limiter's bounds, raised for the sweep when its peaks need more (the ECU refuses a
    # chirp above 90 % of them: ecu_params_ident_ok); put back afterwards like the rest
    w1 = 2.0 * math.pi * args.f1
    need = {"ref.v_max_mm_s": args.amplitude * w1 / 0.85, "ref.a_max_mm_s2": args.amplitude * w1 * w1 / 0.85}
    for n, v in need.items():
        if ecu.read_param(n) < v:
            writes.insert(0, (n, v))
    if args.controller.upper() == "PID" and args.gain_scale != 1.0:
        writes += [(n, ecu.read_param(n) * args.gain_scale) for n in ("pid.pid.kp", "pid.pid.ki", "pid.pid.kd")]
    old = [(n, ecu.read_param(n)) for n, _ in writes]
    logger = None
    try:
        # one value may be refused only until another is written (f0 above the old f1): in passes
        refused = param_load._write_all(
            ecu, [(ecu.param_id(n), "U32" if n.startswith("can.") else "Real", v) for n, v in writes],
            lambda pid: None)
        if refused:
            raise EcuRejected("the ECU refused the experiment: " + "; ".join(str(e) for e in refused.values()),
                              next(iter(refused.values())).result)
        with ecu.keepalive(args.keepalive_period):
            ecu.select(args.controller)
            ecu.set_reference("Hold")
            logger = ChannelGuard(can.Logger(args.log))
            notifier.add_listener(logger)
            ecu.enable()
            try:
                ecu.set_reference("Ident")
                end = time.monotonic() + args.duration + args.settle
                while time.monotonic() < end:
                    s = ecu.wait_status(lambda s: True, args.timeout, "Status", fresh=True)
                    if s.mode != "Run":
                        raise EcuRejected(f"the ECU left RUN during the experiment: {s.mode} ({s.fault})", "Fault")
            finally:
                try:
                    ecu.disable()
                except EcuError as e:
                    print(f"{PROG}: warning: disable at the end failed: {e}", file=sys.stderr)
    finally:
        if logger is not None:
            notifier.remove_listener(logger)
            logger.stop()
        # in passes too: the old f1 may be infeasible until the old amplitude is back
        try:
            left = param_load._write_all(
                ecu, [(ecu.param_id(n), "U32" if n.startswith("can.") else "Real", v) for n, v in reversed(old)],
                lambda pid: None)
        except EcuError as e:
            left = {-1: e}
        for e in left.values():
            print(f"{PROG}: warning: a parameter could not be put back: {e}", file=sys.stderr)


def fit(log: str, out: str, extra: Sequence[str] = ()) -> int:
    """Step 6: the offline fit of issue 21 (assg_tools.ident, `assg-ident LOG --out FILE`): the one
    place this module calls it."""
    try:
        from . import ident  # noqa: PLC0415 (the fit is another branch's module: optional here)
    except ImportError:
        print(f"{PROG}: error: the offline fit (assg_tools.ident) is not installed; the log is {log}: "
              f"fit it with `assg-ident {log} --out {out}`", file=sys.stderr)
        return EXIT_FIT
    return int(ident.main([log, "--out", out, *extra]) or 0)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.keepalive_period = 0.1
    if args.log is None:
        if not args.out:
            print(f"{PROG}: error: give --out FILE (the plant file to fit) or --log FILE (the recording)",
                  file=sys.stderr)
            return EXIT_USAGE
        args.log = str(Path(args.out).with_suffix(".blf"))
    if args.rate_ms < 1 or args.ctl_rate_ms < 1:
        print(f"{PROG}: error: --rate-ms and --ctl-rate-ms must be >= 1", file=sys.stderr)
        return EXIT_USAGE
    try:
        bus = busopt.bus_from_args(args)
    except Exception as e:  # python-can raises many kinds here
        print(busopt.open_error(PROG, args, e), file=sys.stderr)
        return EXIT_BUS
    busopt.enlarge_receive_buffer(bus)
    notifier = can.Notifier(bus, [], timeout=0.1)
    try:
        with Ecu(bus, node=args.node, dbc=args.dbc, timeout=args.timeout, notifier=notifier) as ecu:
            experiment(ecu, notifier, args)
    except EcuTimeout as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return EXIT_TIMEOUT
    except EcuRejected as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return EXIT_REJECTED
    except (EcuError, ValueError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except can.CanError as e:
        print(f"{PROG}: error: CAN: {e}", file=sys.stderr)
        return EXIT_BUS
    finally:
        notifier.stop()
        bus.shutdown()
    print(f"{PROG}: the experiment is logged to {args.log}", file=sys.stderr)
    extra = ["--node", str(args.node)] + (["--dbc", args.dbc] if args.dbc else [])
    return fit(args.log, args.out, extra) if args.out else EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
