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
import select
import socket
import struct
import time
from typing import Any

import can
from can.util import load_environment_config, load_file_config

from . import dbc as _dbc

DEFAULT_INTERFACE = "socketcan"
DEFAULT_CHANNEL = "vcan0"


class ArgumentParser(argparse.ArgumentParser):
    """argparse with the tools' error format: one line on stderr, exit status 2."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (--help for the usage)\n")


def node_arg(text: str) -> int:
    """An argparse type: a node id 1..31 (the default comes from $ASSG_NODE)."""
    try:
        return _dbc.check_node(int(text, 0))
    except ValueError:
        env = os.environ.get("ASSG_NODE")
        src = " (from $ASSG_NODE)" if env is not None and env == text else ""
        raise argparse.ArgumentTypeError(f"{text!r}{src} is not a node id {_dbc.NODE_MIN}..{_dbc.NODE_MAX}") from None


def default_node() -> str:
    """The default of --node, as text for argparse to check: $ASSG_NODE, else "1"."""
    return os.environ.get("ASSG_NODE", "1")


def positive(text: str) -> float:
    """An argparse type: a finite number > 0 (seconds)."""
    v = nonnegative(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be > 0")
    return v


def count(text: str) -> int:
    """An argparse type: a whole number >= 0."""
    try:
        v = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be >= 0")
    return v


def nonnegative(text: str) -> float:
    """An argparse type: a finite number >= 0 (seconds; 0 often means "until Ctrl-C")."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (v >= 0 and v != float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number >= 0")
    return v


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
        g.add_argument("--node", type=node_arg, default=default_node(),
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


#: Linux <linux/in.h>: Python's socket module has neither name
_IP_PKTINFO, _IP_MULTICAST_ALL = 8, 49


def own_group_only(bus: can.BusABC) -> can.BusABC:
    """Make a python-can udp_multicast bus (IPv4) deliver only the datagrams sent to its own group.

    python-can 4.6.1 binds its socket to ``("", port)``, and Linux delivers to such a socket the
    datagrams of every group that any socket of the host joined on that port (``IP_MULTICAST_ALL``
    is on by default): a tool on 239.74.164.32 heard a vECU on .31 as its own ECU.  Here the socket
    gets ``IP_MULTICAST_ALL`` off (the kernel then delivers only the groups this socket joined) and
    ``IP_PKTINFO``, and its receive reads each datagram's destination address and drops the ones
    not sent to the bus's group (those queued before the option was set), counting them in
    ``bus.assg_foreign_datagrams``.  Other buses are returned unchanged; calling it twice is
    harmless.  ``Ecu`` and every CLI apply it."""
    mc = getattr(bus, "_multicast", None)
    sock = getattr(mc, "_socket", None)
    if mc is None or sock is None or getattr(bus, "assg_own_group", False):
        return bus
    if sock.family != socket.AF_INET:
        return bus  # IPv6: the ECU accepts IPv4 groups only (docs/linux_can.md)
    group = socket.inet_aton(socket.gethostbyname(mc.group))
    sock.setsockopt(socket.IPPROTO_IP, _IP_MULTICAST_ALL, 0)
    sock.setsockopt(socket.IPPROTO_IP, _IP_PKTINFO, 1)
    ts_size = struct.calcsize("@ll")
    anc = socket.CMSG_SPACE(12) + (socket.CMSG_SPACE(ts_size) if mc.timestamp_nanosecond else 0)
    bus.assg_foreign_datagrams = 0

    def recv(timeout: float | None = None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                ready, _, _ = select.select([sock], [], [], left)
            except OSError as exc:
                raise can.CanOperationError(f"Failed to wait for IP/UDP socket: {exc}") from exc
            if not ready:
                return None
            data, ancdata, _flags, sender = sock.recvmsg(mc.max_buffer, anc)
            dst, stamp = None, None
            for level, kind, cdata in ancdata:
                if level == socket.IPPROTO_IP and kind == _IP_PKTINFO and len(cdata) >= 12:
                    dst = cdata[8:12]  # struct in_pktinfo: ifindex, spec_dst, addr (the header's destination)
                elif level == socket.SOL_SOCKET and len(cdata) >= ts_size:
                    sec, nsec = struct.unpack("@ll", cdata[:ts_size])
                    stamp = sec + nsec * 1e-9
            if dst is not None and dst != group:
                bus.assg_foreign_datagrams += 1
                continue
            return data, sender, time.time() if stamp is None else stamp

    mc.recv = recv
    bus.assg_own_group = True
    return bus


def open_bus(interface: str | None = None, channel: str | None = None, bitrate: int | None = None,
             **kwargs: Any) -> can.BusABC:
    """``can.Bus`` with the defaults above (a udp_multicast bus hears only its own group:
    :func:`own_group_only`)."""
    interface, channel = resolve(interface, channel)
    if bitrate is not None:
        kwargs["bitrate"] = bitrate
    return own_group_only(can.Bus(interface=interface, channel=channel, **kwargs))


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
