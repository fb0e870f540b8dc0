"""assg-ctl: command one assg ECU over CAN (docs/tools.md).

  assg-ctl status                       latest Status (mode, controller, reference, fault)
  assg-ctl enable [--hold S]            IDLE -> RUN (--hold: keep it alive S s, 0 = until Ctrl-C, then disable)
  assg-ctl disable | reset | save
  assg-ctl select ASSG                  PID, FPID, SMCPID, ASSG, PID_FF, ASSG_FF, ADRC, SMITHPID
  assg-ctl ref sine | ref step --level 300
  assg-ctl setpoint 250                 one streamed set-point (Stream shape)
  assg-ctl param get NAME... | param set NAME VALUE | param list [--values]
  assg-ctl param load params/ctl_pid.ini [--save]   deploy a controller file, verified by read-back
  assg-ctl diag                         Diagnostics counters
  assg-ctl keepalive --duration 10      only the keep-alive (Command None at 10 Hz)
  assg-ctl run --shape sine --duration 10 [--controller ASSG] [--level MM]

Exit status: 0 done; 1 the ECU refused (or is in FAULT, or the request is not valid
in its mode); 2 usage (a bad value, also one this tool refuses before sending it);
3 timeout (no answer); 4 the bus could not be opened, failed, or two ECUs answer as
the node.  Errors are one line on stderr.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from typing import Any, Sequence

import can

from . import busopt, param_load
from . import dbc as _dbc
from .ecu import Ecu, EcuConflict, EcuError, EcuRejected, EcuTimeout, ValueRefused, format_value

EXIT_OK, EXIT_REJECTED, EXIT_USAGE, EXIT_TIMEOUT, EXIT_BUS = 0, 1, 2, 3, 4
#: Status frames a plain `enable` still watches after RUN (0.3 s at can.status_ms 100): two ECUs
#: answering as the node show in them (nodecheck), and it then disables both and exits 4
CONFIRM_STATUS = 3
#: the commands that may leave an ECU in RUN or moving: on two ECUs as the node they end with a Disable
MOVING = ("enable", "run", "ref", "setpoint", "select", "keepalive", "reset")
PROG = "assg-ctl"


def build_parser() -> argparse.ArgumentParser:
    p = busopt.ArgumentParser(prog=PROG, description="Command an assg ECU over CAN.",
                                epilog="Exit status: 0 ok, 1 refused/fault, 2 usage, 3 timeout, 4 bus error.")
    busopt.add_bus_arguments(p)
    p.add_argument("-t", "--timeout", type=busopt.positive, default=1.0, help="answer timeout in s (default 1.0)")
    p.add_argument("--keepalive-period", type=busopt.positive, default=0.1, help="keep-alive period in s (default 0.1)")
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")

    sub.add_parser("status", help="print the latest Status").add_argument(
        "--json", action="store_true", help="as one JSON object")
    e = sub.add_parser("enable", help="IDLE -> RUN")
    e.add_argument("--hold", type=busopt.nonnegative, metavar="S",
                   help="keep the ECU alive for S s (0: until Ctrl-C), then disable")
    sub.add_parser("disable", help="RUN -> IDLE")
    sub.add_parser("reset", help="FAULT -> INIT")
    sub.add_parser("save", help="save the parameters to the ECU's store (not in RUN)")
    s = sub.add_parser("select", help="select the controller")
    s.add_argument("controller", help="PID, FPID, SMCPID, ASSG, PID_FF, ASSG_FF, ADRC or SMITHPID")
    r = sub.add_parser("ref", help="start a reference shape")
    r.add_argument("shape", help="hold, step, ramp, sine, trapezoid, stream")
    r.add_argument("--level", type=float, help="target in mm (hold, step, ramp)")
    r.add_argument("--no-confirm", action="store_true", help="do not wait for Status.RefShape (RUN only)")
    sp = sub.add_parser("setpoint", help="send one streamed set-point")
    sp.add_argument("mm", type=float)

    pa = sub.add_parser("param", help="parameters")
    psub = pa.add_subparsers(dest="pcmd", required=True, metavar="get|set|list|load")
    g = psub.add_parser("get", help="read parameters")
    g.add_argument("names", nargs="+", metavar="NAME")
    st = psub.add_parser("set", help="write a parameter (acknowledged)")
    st.add_argument("name")
    st.add_argument("value")
    ls = psub.add_parser("list", help="the parameter table of the DBC")
    ls.add_argument("--values", action="store_true", help="read every value from the ECU")
    ld = psub.add_parser("load", help="load a params/ctl_<name>.ini, verify by read-back (refused: nothing changes)")
    ld.add_argument("file")
    ld.add_argument("--controller", help="the file's controller (default: from ctl_<name>.ini)")
    ld.add_argument("--save", action="store_true", help="then save the set to the ECU's store")

    sub.add_parser("diag", help="Diagnostics counters (pages 0-9)").add_argument(
        "--json", action="store_true")
    k = sub.add_parser("keepalive", help="send only keep-alives")
    k.add_argument("--duration", type=busopt.nonnegative, default=0.0, help="s (default 0: until Ctrl-C)")
    ru = sub.add_parser("run", help="select, set the reference, enable, keep alive, disable")
    ru.add_argument("--shape", default="sine", help="reference shape (default sine)")
    ru.add_argument("--level", type=float, help="target in mm (hold, step, ramp)")
    ru.add_argument("--controller", help="select this controller first")
    ru.add_argument("--duration", type=busopt.nonnegative, default=10.0, help="s in RUN (default 10)")
    ru.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


class _Stop:
    """SIGINT/SIGTERM end a wait cleanly."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self._old: dict[int, Any] = {}

    def __enter__(self) -> "_Stop":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, lambda *_: self.event.set())
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, h in self._old.items():
            signal.signal(sig, h)

    def wait(self, seconds: float) -> bool:
        """Wait ``seconds`` (<= 0: forever); True if stopped early."""
        if seconds <= 0:
            while not self.event.wait(0.5):
                pass
            return True
        return self.event.wait(seconds)


def _print_status(st, as_json: bool = False) -> None:
    if as_json:
        print(json.dumps({"mode": st.mode, "controller": st.controller, "ref_shape": st.ref_shape,
                          "fault": st.fault, "fault_code": st.fault_code, "sensor_valid": st.sensor_valid,
                          "master_alive": st.master_alive, "tick": st.tick}))
    else:
        print(st)


def _hold(ecu: Ecu, seconds: float, quiet: bool, what: str) -> None:
    """Keep alive while in RUN for ``seconds`` (0: until a signal); raise if RUN ends."""
    t0 = time.monotonic()
    with _Stop() as stop:
        last = t0
        while True:
            left = seconds - (time.monotonic() - t0) if seconds > 0 else 1.0
            if left <= 0 or stop.event.is_set():
                break
            st = ecu.status(fresh=True, timeout=max(ecu.timeout, 0.5))
            if st.mode != "Run":
                fault = f" (fault {st.fault})" if st.mode == "Fault" else ""
                raise EcuRejected(f"{what}: the ECU left RUN: mode {st.mode.upper()}{fault}", "State")
            now = time.monotonic()
            if not quiet and now - last >= 1.0:
                last = now
                tf = ecu.telemetry.get("TelemetryFast")
                extra = ""
                if tf:
                    extra = (f", ref {tf['Reference']:.2f} mm, pos {tf['Position']:.2f} mm, "
                             f"err {tf['Error']:+.3f} mm")
                print(f"{PROG}: {now - t0:5.1f} s: {st.mode}, {st.controller}, {st.ref_shape}{extra}",
                      file=sys.stderr)


def _cmd(ecu: Ecu, args: argparse.Namespace) -> int:
    c = args.cmd
    kp = args.keepalive_period
    if c == "status":
        _print_status(ecu.status(), args.json)
    elif c == "enable":
        if args.hold is None:
            st = ecu.enable()
            for _ in range(CONFIRM_STATUS):  # watch a little longer: two ECUs as the node show by then
                ecu.status(fresh=True)
            print(st)
            print(f"{PROG}: note: nothing keeps the ECU alive after this command: it faults after "
                  "can.master_timeout_ms (use --hold, 'keepalive' or 'run')", file=sys.stderr)
        else:
            with ecu.keepalive(kp):
                print(ecu.enable())
                try:
                    _hold(ecu, args.hold, True, "enable --hold")
                finally:
                    _safe_disable(ecu)
    elif c == "disable":
        print(ecu.disable())
    elif c == "reset":
        print(ecu.reset())
    elif c == "save":
        ecu.save()
        print("save requested (the ECU does not acknowledge it: see 'assg-ctl diag' RejectedState)")
    elif c == "select":
        print(ecu.select(args.controller))
    elif c == "ref":
        confirm = False if args.no_confirm else None
        ecu.set_reference(args.shape, args.level, confirm=confirm)
        st = ecu.status()
        pend = "" if st.mode == "Run" else " (starts when RUN starts)"
        print(f"reference {ecu.shape_name(args.shape)}"
              + (f" level {args.level:g} mm" if args.level is not None else "") + f" sent{pend}")
    elif c == "setpoint":
        ecu.stream_setpoint(args.mm)
        print(f"set-point {args.mm:g} mm sent")
    elif c == "param":
        return _param(ecu, args)
    elif c == "diag":
        d = ecu.diagnostics(timeout=max(2.5, ecu.timeout))
        if args.json:
            print(json.dumps(d))
        else:
            for k, v in d.items():
                print(f"{k:16s} {v}")
    elif c == "keepalive":
        with ecu.keepalive(kp), _Stop() as stop:
            stop.wait(args.duration)
    elif c == "run":
        _run(ecu, args)
    return EXIT_OK


def _safe_disable(ecu: Ecu) -> None:
    if ecu.conflict is not None:  # two ECUs answer as this node: both obey a Disable, no wait
        try:
            ecu.command("Disable", force=True)
        except (EcuError, can.CanError):
            pass
        return
    try:
        st = ecu.status()
        if st.mode in ("Run", "Idle"):
            ecu.disable()
    except EcuError as e:
        print(f"{PROG}: warning: disable at the end failed: {e}", file=sys.stderr)


def _run(ecu: Ecu, args: argparse.Namespace) -> None:
    shape = ecu.shape_name(args.shape)
    with ecu.keepalive(args.keepalive_period):
        if args.controller:
            ecu.select(args.controller)
        st = ecu.status()
        if st.mode == "Fault":
            raise EcuRejected(f"run: the ECU is in FAULT ({st.fault}): 'assg-ctl reset' first", "State")
        ecu.set_reference(shape, args.level, confirm=st.mode == "Run")
        ecu.enable()
        try:
            ecu.wait_status(lambda s: s.ref_shape == shape, ecu.timeout, f"Status.RefShape {shape}")
            if not args.quiet:
                print(f"{PROG}: RUN with {ecu.status().controller}, reference {shape}, for {args.duration:g} s",
                      file=sys.stderr)
            _hold(ecu, args.duration, args.quiet, "run")
        finally:
            _safe_disable(ecu)
    print(ecu.status())


def _param(ecu: Ecu, args: argparse.Namespace) -> int:
    if args.pcmd == "get":
        for n in args.names:
            r = ecu.read_param_full(n)
            print(f"{r.param} = {format_value(r.value)}  ({r.kind}, id {r.param_id})")
    elif args.pcmd == "set":
        pid = ecu.param_id(args.name)
        kind = ecu.param_kind(pid)
        text = args.value
        try:
            value: float | int = int(text, 0) if kind == "U32" else float(text)
        except ValueError:
            raise ValueError(f"{_dbc.param_name(ecu.db, pid)} is {kind}: {text!r} is not "
                             f"{'an integer' if kind == 'U32' else 'a number'}") from None
        v = ecu.write_param(pid, value, kind=kind)
        print(f"{_dbc.param_name(ecu.db, pid)} = {format_value(v)}  ({kind}, acknowledged)")
    elif args.pcmd == "load":
        back = param_load.load(ecu, args.file, args.controller, save=args.save)
        print(f"{args.file}: {len(back)} parameters loaded and read back" + (", saved" if args.save else ""))
    elif args.pcmd == "list":
        for pid, name in sorted(ecu.param_names().items()):
            if args.values:
                r = ecu.read_param_full(pid)
                print(f"{pid:5d}  {name:40s} {r.kind:4s} {format_value(r.value)}")
            else:
                print(f"{pid:5d}  {name}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    return busopt.run_cli(_main, argv)


def _value_after_dashes(argv: list[str]) -> list[str]:
    """``param set NAME -inf`` / ``-1e39``: argparse takes a value that starts with '-' and is not a
    plain negative number for an option; a ``--`` before it makes it the VALUE."""
    for i in range(len(argv) - 3):
        if argv[i] == "param" and argv[i + 1] == "set" and argv[i + 3].startswith("-") and "--" not in argv[i:]:
            return argv[:i + 3] + ["--"] + argv[i + 3:]
    return argv


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(_value_after_dashes(list(sys.argv[1:] if argv is None else argv)))
    # param list without --values needs no bus
    if args.cmd == "param" and args.pcmd == "list" and not args.values:
        try:
            db = _dbc.load_db(args.dbc)
        except (_dbc.DbcError, OSError) as e:
            print(f"{PROG}: error: {e}", file=sys.stderr)
            return EXIT_USAGE
        for pid, name in sorted(_dbc.param_table(db).items()):
            print(f"{pid:5d}  {name}")
        return EXIT_OK
    try:
        bus = busopt.bus_from_args(args)
    except Exception as e:  # python-can raises many kinds here
        print(busopt.open_error(PROG, args, e), file=sys.stderr)
        return EXIT_BUS
    try:
        with Ecu(bus, node=args.node, dbc=args.dbc, timeout=args.timeout) as ecu:
            try:
                return _cmd(ecu, args)
            except EcuConflict:
                if args.cmd in MOVING:  # two ECUs may have taken it: both obey a Disable
                    _safe_disable(ecu)
                raise
    except EcuConflict as e:
        print(f"{PROG}: error: {_one_line(e)}", file=sys.stderr)
        return EXIT_BUS
    except EcuTimeout as e:
        print(f"{PROG}: error: {_one_line(e)}", file=sys.stderr)
        return EXIT_TIMEOUT
    except ValueRefused as e:
        print(f"{PROG}: error: {_one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
    except EcuRejected as e:
        print(f"{PROG}: error: {_one_line(e)}", file=sys.stderr)
        return EXIT_REJECTED
    except (EcuError, _dbc.DbcError, ValueError, KeyError) as e:
        msg = e.args[0] if isinstance(e, KeyError) and e.args else e
        print(f"{PROG}: error: {_one_line(msg)}", file=sys.stderr)
        return EXIT_USAGE
    except can.CanError as e:
        print(f"{PROG}: error: CAN: {_one_line(e)}", file=sys.stderr)
        return EXIT_BUS
    finally:
        bus.shutdown()


def _one_line(e: object) -> str:
    return " ".join(str(e).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
