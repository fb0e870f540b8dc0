"""Bus options shared by the CLIs, following python-can.

``-i/--interface``, ``-c/--channel`` and ``-b/--bitrate`` as in
``python -m can.logger``; what is not given comes from python-can's own
configuration (``CAN_INTERFACE``, ``CAN_CHANNEL``, ``CAN_BITRATE``,
``~/.canrc`` / ``~/can.conf``), and when nothing configures an interface at all
the default is socketcan on vcan0.  ``--node`` (1..31) and ``--dbc`` (or
``$ASSG_DBC``) select the ECU and the protocol file.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

import can
from can.util import load_environment_config, load_file_config

from . import dbc as _dbc

DEFAULT_INTERFACE = "socketcan"
DEFAULT_CHANNEL = "vcan0"


def _node(text: str) -> int:
    try:
        return _dbc.check_node(int(text, 0))
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_bus_arguments(parser: argparse.ArgumentParser, *, node: bool = True, dbc: bool = True) -> None:
    g = parser.add_argument_group("bus (python-can; unset: CAN_INTERFACE/CAN_CHANNEL, ~/.canrc, "
                                  f"else {DEFAULT_INTERFACE} {DEFAULT_CHANNEL})")
    g.add_argument("-i", "--interface", help="python-can interface: socketcan, udp_multicast, virtual, ...")
    g.add_argument("-c", "--channel", help="channel: vcan0, can0, 239.74.163.2, ...")
    g.add_argument("-b", "--bitrate", type=int, help="bit rate in bit/s (passed to the interface; "
                   "also the reference of the bus-load percentages, default 500000)")
    g.add_argument("--bus-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="extra keyword argument of can.Bus (repeatable), e.g. port=43114")
    if node:
        g.add_argument("--node", type=_node, default=int(os.environ.get("ASSG_NODE", "1")),
                       help="ECU node id 1..31 (default 1, or $ASSG_NODE)")
    if dbc:
        g.add_argument("--dbc", help=f"DBC file (default ${_dbc.DBC_ENV} or the package's copy of "
                       "firmware/can/assg.dbc)")


def interface_configured() -> bool:
    """True if python-can's configuration (environment or config file) names an interface."""
    if can.rc.get("interface") or can.rc.get("bustype"):
        return True
    for cfg in (load_environment_config(), load_file_config()):
        if cfg.get("interface") or cfg.get("bustype"):
            return True
    return False


def resolve(interface: str | None = None, channel: str | None = None) -> tuple[str | None, str | None]:
    """The (interface, channel) to pass to ``can.Bus``: None means "from python-can's
    configuration"; with no configuration at all, socketcan vcan0."""
    if interface is None and not interface_configured():
        interface = DEFAULT_INTERFACE
        if channel is None and not (can.rc.get("channel") or load_environment_config().get("channel")
                                    or load_file_config().get("channel")):
            channel = DEFAULT_CHANNEL
    return interface, channel


def _cast(v: str) -> Any:
    for f in (int, float):
        try:
            return f(v)
        except ValueError:
            pass
    if v.lower() in ("true", "false"):
        return v.lower() == "true"
    return v


#: Receive buffer a recorder (assg-log) asks for on the bus's socket (the kernel doubles it): 4 MiB
#: hold about 5,000 queued frames, 0.5 s of a full 1 Mbit/s bus, when the machine stalls it now and then.
RCVBUF_BYTES = 2 * 1024 * 1024
_SO_RCVBUFFORCE, _SO_MEMINFO, _SK_MEMINFO_DROPS = 33, 55, 8  # Linux <asm-generic/socket.h>, sock_diag.h


def _bus_socket(bus: can.BusABC):
    """The receiving socket of a socketcan or udp_multicast bus (python-can 4.6 internals), else None."""
    sock = getattr(bus, "socket", None)  # socketcan
    if sock is None:
        sock = getattr(getattr(bus, "_multicast", None), "_socket", None)  # udp_multicast
    return sock if hasattr(sock, "setsockopt") else None


def enlarge_receive_buffer(bus: can.BusABC, nbytes: int = RCVBUF_BYTES) -> int | None:
    """Ask for an nbytes receive buffer (SO_RCVBUFFORCE as root, else SO_RCVBUF, capped at
    net.core.rmem_max); the size granted, or None for a bus without a socket (virtual)."""
    import socket
    sock = _bus_socket(bus)
    if sock is None:
        return None
    try:
        sock.setsockopt(socket.SOL_SOCKET, _SO_RCVBUFFORCE, nbytes)
    except OSError:
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, nbytes)
        except OSError:
            pass
    return sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)


def socket_drops(bus: can.BusABC) -> int | None:
    """Frames the kernel dropped on the bus's socket because its queue was full (SO_MEMINFO), or None."""
    import socket
    import struct
    sock = _bus_socket(bus)
    if sock is None:
        return None
    try:
        raw = sock.getsockopt(socket.SOL_SOCKET, _SO_MEMINFO, 4 * (_SK_MEMINFO_DROPS + 1))
    except OSError:
        return None
    return struct.unpack(f"{len(raw) // 4}I", raw[: len(raw) // 4 * 4])[_SK_MEMINFO_DROPS]


def open_bus(interface: str | None = None, channel: str | None = None, bitrate: int | None = None,
             **kwargs: Any) -> can.BusABC:
    """``can.Bus`` with the defaults above."""
    interface, channel = resolve(interface, channel)
    if bitrate is not None:
        kwargs["bitrate"] = bitrate
    return can.Bus(interface=interface, channel=channel, **kwargs)


def bus_from_args(args: argparse.Namespace) -> can.BusABC:
    extra = {}
    for kv in getattr(args, "bus_arg", []) or []:
        k, sep, v = kv.partition("=")
        if not sep:
            raise ValueError(f"--bus-arg {kv!r}: expected KEY=VALUE")
        extra[k.strip()] = _cast(v.strip())
    return open_bus(args.interface, args.channel, args.bitrate, **extra)


def describe_args(args: argparse.Namespace) -> str:
    """The bus the options select, for error messages: "socketcan vcan0"."""
    i, c = resolve(args.interface, args.channel)
    return f"{i or 'interface from the python-can config'} {c or '(default channel)'}"


def open_error(prog: str, args: argparse.Namespace, e: Exception) -> str:
    return f"{prog}: error: cannot open the CAN bus ({describe_args(args)}): {type(e).__name__}: {e}"


def describe(bus: can.BusABC) -> str:
    info = getattr(bus, "channel_info", "") or ""
    return f"{type(bus).__name__} {info}".strip()


def run_cli(main_fn, argv=None) -> int:
    """Run a CLI's main; output piped into a closed pipe (e.g. ``| head``) ends quietly."""
    import os
    import sys
    try:
        return main_fn(argv)
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
