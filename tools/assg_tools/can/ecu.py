"""Talk to one assg ECU over CAN: :class:`Ecu`.

The master's side of the protocol of firmware/can/assg.dbc (docs/can.md):
E2E-protected commands (CRC-8 + one alive-counter sequence for all master frames), parameter
access with acknowledgement, the Status/telemetry/diagnostics it publishes, and
a background keep-alive.

A minimal session::

    import can
    from assg_tools.can import Ecu

    with can.Bus(interface="udp_multicast", channel="239.74.163.2") as bus, Ecu(bus, node=1) as ecu:
        ecu.write_param("ref.sine_amplitude_mm", 50.0)
        ecu.select("ASSG")
        ecu.set_reference("sine")
        with ecu.keepalive():          # Command None every 0.1 s while in the block
            ecu.enable()               # waits for Status.Mode == Run
            time.sleep(10)
            print(ecu.telemetry["TelemetryFast"]["Error"])
            ecu.disable()

Threads: a python-can Notifier thread delivers frames (the one you pass, or one
the Ecu starts); any number of user threads and the keep-alive thread may send.
Every send takes the next counter of the one sequence the ECU checks across all
four master messages (docs/protocol.md) and hands the frame to the bus under one
lock, so the ECU sees the sequence in order.
"""

from __future__ import annotations

import contextlib
import math
import queue
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

import can
from cantools.database.can import Database
from cantools.database.errors import EncodeError

from . import dbc as _dbc
from . import e2e, nodecheck
from .busopt import own_group_only

DEFAULT_TIMEOUT = 1.0
#: Command None frames sent before the first real frame of a session (see Ecu.send).
PRIMING_FRAMES = 2
MODES = ("Init", "Idle", "Run", "Fault")
#: The pages of Diagnostics (the DBC's multiplexer Page): all are sent every can.diag_ms.
DIAG_PAGES = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9)
#: Diagnostics LinkState values.
LINK_STATES = ("ErrorActive", "ErrorPassive", "BusOff", "NotMeasured")
#: Reference shapes that take a Level.
LEVEL_SHAPES = ("Hold", "Step", "Ramp")
SHAPE_ALIASES = {"trap": "Trapezoid", "sin": "Sine"}
#: The parameters that bound Reference.Level and Setpoint.Position.
LIMIT_PARAMS = ("mon.pos_min_mm", "mon.pos_max_mm")
#: the cylinder's stroke [mm]: the ECU refuses a level or set-point outside 0..STROKE_MM
#: (firmware/app/ecu_params.h ECU_STROKE_MM; the DBC's Level and Position comments)
STROKE_MM = 500.0
#: how far inside the running controller's [y_min_mm, y_max_mm] every level and shape must stay
#: (firmware/app/ecu_params.h ECU_REF_MARGIN_MM, ecu_params_ref_window)
REF_MARGIN_MM = 5.0
#: the share of ref.v_max_mm_s and ref.a_max_mm_s2 a sinusoid may need (ecu_params.h ECU_REF_SHARE_PCT)
REF_SHARE = 0.9
#: task.controller values -> the prefix of that controller's parameters
CONTROLLER_PREFIX = ("pid", "fpid", "smcpid", "assg", "pid_ff", "assg_ff", "adrc", "smithpid")


# ---------------------------------------------------------------- exceptions
class EcuError(Exception):
    """Base of the errors raised by :class:`Ecu`."""


class EcuTimeout(EcuError, TimeoutError):
    """The ECU did not answer (or did not reach a state) in time."""


class EcuConflict(EcuError):
    """Two ECUs answer as this node (their Status Ticks interleave, :mod:`.nodecheck`): nothing
    received from the node can be told apart, so the Ecu sends nothing more and every wait raises
    this (``Ecu.command(..., force=True)`` still sends, e.g. a final Disable, which both obey)."""


class EcuRejected(EcuError):
    """The ECU refused a request (or would: the request is not valid in its mode).

    ``result`` is the reason's name (a ParamResponse Result such as "Range", or
    "State" for a request not valid in the current mode)."""

    def __init__(self, message: str, result: str = "Rejected") -> None:
        super().__init__(message)
        self.result = result


class ValueRefused(EcuRejected, ValueError):
    """A level or set-point that this Ecu refuses before sending it, because the ECU would refuse
    it (outside the stroke or the position window): a bad value (result "Range"), not an answer
    of the ECU.  It is an :class:`EcuRejected` and a ``ValueError``."""

    def __init__(self, message: str) -> None:
        super().__init__(message, "Range")


class ParamError(EcuRejected):
    """A ParamResponse with a Result other than Ok."""

    def __init__(self, message: str, result: str, param: str, value: float | int | None) -> None:
        super().__init__(message, result)
        self.param = param
        self.value = value


class EcuFault(EcuRejected):
    """The ECU went to (or is in) FAULT."""

    def __init__(self, message: str, fault: str) -> None:
        super().__init__(message, "Fault")
        self.fault = fault


# -------------------------------------------------------------------- values
@dataclass(frozen=True)
class Status:
    """One decoded Status frame."""

    mode: str
    controller: str
    ref_shape: str
    sensor_valid: bool
    master_alive: bool
    fault: str
    fault_code: int
    tick: int
    timestamp: float
    ref_limited: bool = False

    def __str__(self) -> str:
        s = (f"mode {self.mode}, controller {self.controller}, reference {self.ref_shape}"
             + (" (limited: joining the shape)" if self.ref_limited else "")
             + f", fault {self.fault}, sensor {'valid' if self.sensor_valid else 'INVALID'}, "
             f"master {'alive' if self.master_alive else 'not alive'}, tick {self.tick}")
        return s


@dataclass(frozen=True)
class Sample:
    """The latest frame of one message: its decoded signals (physical values,
    VAL_ signals as numbers), reception timestamp and sequence number."""

    name: str
    timestamp: float
    signals: dict[str, Any]
    seq: int


@dataclass(frozen=True)
class ParamValue:
    """The answer to a parameter request."""

    param: str
    param_id: int
    kind: str            # "Real" or "U32"
    value: float | int   # value in effect after the request
    result: str          # "Ok", ...
    timestamp: float


@dataclass
class _Pending:
    key: tuple[int, int, int]
    event: threading.Event = field(default_factory=threading.Event)
    response: dict[str, Any] | None = None
    timestamp: float = 0.0


class Telemetry:
    """The latest frame of every ECU message (``ecu.telemetry["TelemetryFast"]["Error"]``)
    and frame counts; :meth:`wait` blocks for a (fresh) frame."""

    def __init__(self, cond: threading.Condition, conflict: Callable[[], str | None] = lambda: None) -> None:
        self._cond = cond
        self._conflict = conflict
        self._latest: dict[str, Sample] = {}
        self.counts: dict[str, int] = {}

    def _put(self, s: Sample) -> None:  # called with the condition held
        self._latest[s.name] = s
        self.counts[s.name] = self.counts.get(s.name, 0) + 1

    def latest(self, name: str) -> Sample | None:
        with self._cond:
            return self._latest.get(name)

    def get(self, name: str, default: Any = None) -> dict[str, Any] | Any:
        s = self.latest(name)
        return default if s is None else dict(s.signals)

    def __getitem__(self, name: str) -> dict[str, Any]:
        s = self.latest(name)
        if s is None:
            raise KeyError(f"no {name} frame received yet")
        return dict(s.signals)

    def __contains__(self, name: str) -> bool:
        return self.latest(name) is not None

    def names(self) -> list[str]:
        with self._cond:
            return sorted(self._latest)

    def seq(self, name: str) -> int:
        with self._cond:
            return self.counts.get(name, 0)

    def wait(self, name: str, timeout: float = DEFAULT_TIMEOUT, fresh: bool = True) -> Sample:
        """The next ``name`` frame (``fresh``) or the latest one, waiting up to ``timeout``."""
        with self._cond:
            start = self.counts.get(name, 0) if fresh else 0
            ok = self._cond.wait_for(lambda: self._conflict() is not None or self.counts.get(name, 0) > start,
                                     timeout)
            if self._conflict() is not None:
                raise EcuConflict(self._conflict())
            if not ok:
                raise EcuTimeout(f"no {name} frame within {timeout:g} s")
            return self._latest[name]


class _Listener(can.Listener):
    def __init__(self, ecu: "Ecu") -> None:
        self._ecu = ecu

    def on_message_received(self, msg: can.Message) -> None:
        self._ecu._on_frame(msg)

    def on_error(self, exc: Exception) -> None:
        # One malformed frame/datagram must not kill the Notifier thread.
        self._ecu.rx_errors += 1
        self._ecu.last_rx_error = exc

    def stop(self) -> None:
        pass


# ----------------------------------------------------------------------- Ecu
class Ecu:
    """The master's handle of one ECU (node 1..31) on a python-can bus.

    :param bus: any python-can bus (socketcan, udp_multicast, virtual, ...)
    :param node: the ECU's node id; every identifier is ``dbc_id - 1 + node``
    :param dbc: path of the DBC or a loaded cantools Database (default: --dbc/
        $ASSG_DBC/the package's copy of firmware/can/assg.dbc)
    :param notifier: an existing ``can.Notifier`` of ``bus`` to attach to (a bus
        can have only one); by default the Ecu starts its own
    :param timeout: default timeout of waits and acknowledgements [s]
    :param prime: send two keep-alive Commands before the first frame of a
        session (see :meth:`send`), so that it is accepted whatever counter the
        ECU saw last
    """

    def __init__(self, bus: can.BusABC, node: int = 1, dbc: str | Database | None = None, *,
                 notifier: can.Notifier | None = None, timeout: float = DEFAULT_TIMEOUT,
                 prime: bool = True) -> None:
        self.bus = own_group_only(bus)  # udp_multicast: only the datagrams sent to its own group
        self.node = _dbc.check_node(node)
        self.db = _dbc.load_db(dbc)
        self.timeout = float(timeout)
        self.prime = prime
        self._ids = _dbc.IdMap(self.db, [self.node])
        self._e2e = {m.name: m for m in _dbc.e2e_messages(self.db)}
        self._counter = e2e.AliveCounter()  # one sequence for all master frames
        self._primed = False
        self._tx_lock = threading.RLock()
        self._cond = threading.Condition(threading.RLock())
        #: set (a one-line message) when two ECUs answer as this node: see :class:`EcuConflict`
        self.conflict: str | None = None
        self._ticks = nodecheck.TickWatch()
        self.telemetry = Telemetry(self._cond, lambda: self.conflict)
        self._status: Status | None = None
        self._status_seq = 0
        self._diag: dict[int, tuple[int, dict[str, Any]]] = {}
        self._diag_seq = 0
        self._pending: dict[tuple[int, int, int], _Pending] = {}
        self._kinds: dict[int, str] = {}
        self._limits: tuple[float, float] | None = None
        self._limit_ids = {pid for pid, n in _dbc.param_table(self.db).items()
                           if n in LIMIT_PARAMS or n == "task.controller" or n.endswith((".y_min_mm", ".y_max_mm"))}
        self._subscribers: list[tuple[queue.Queue, frozenset[str] | None]] = []
        self._callbacks: list[Callable[[Sample], None]] = []
        self.rx_frames = 0
        self.rx_errors = 0
        self.rx_decode_errors = 0
        self.rx_dropped = 0
        self.last_rx_error: Exception | None = None
        self.tx_frames = 0
        self.keepalive_errors = 0
        self.last_keepalive_error: Exception | None = None
        self._ka_thread: threading.Thread | None = None
        self._ka_stop = threading.Event()
        self._ka_period = 0.1
        self._owns_bus = False
        self._listener = _Listener(self)
        if notifier is None:
            self._notifier: can.Notifier | None = can.Notifier(bus, [self._listener], timeout=0.1)
            self._external_notifier = None
        else:
            notifier.add_listener(self._listener)
            self._notifier = None
            self._external_notifier = notifier
        self._closed = False

    # ------------------------------------------------------------ life cycle
    @classmethod
    def open(cls, interface: str | None = None, channel: str | None = None, bitrate: int | None = None,
             node: int = 1, dbc: str | Database | None = None, bus_kwargs: dict | None = None,
             **kwargs: Any) -> "Ecu":
        """Open a bus (python-can config rules, default socketcan vcan0) and an Ecu that owns it."""
        from .busopt import open_bus

        bus = open_bus(interface, channel, bitrate, **(bus_kwargs or {}))
        try:
            ecu = cls(bus, node=node, dbc=dbc, **kwargs)
        except Exception:
            bus.shutdown()
            raise
        ecu._owns_bus = True
        return ecu

    def close(self) -> None:
        """Stop the keep-alive and the Ecu's notifier (and the bus if :meth:`open` made it)."""
        if self._closed:
            return
        self._closed = True
        self.stop_keepalive()
        if self._notifier is not None:
            self._notifier.stop()
        elif self._external_notifier is not None:
            with contextlib.suppress(ValueError):
                self._external_notifier.remove_listener(self._listener)
        if self._owns_bus:
            self.bus.shutdown()

    def __enter__(self) -> "Ecu":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------- sending
    def frame_id(self, name: str) -> int:
        """The identifier of message ``name`` for this node."""
        return self._ids.frame_id(name, self.node)

    def encode(self, name: str, counter: int, **signals: Any) -> can.Message:
        """An E2E-protected frame of master message ``name`` with the given counter
        (cantools encodes the signals; CRC and Counter are filled in here)."""
        m = self._e2e.get(name)
        if m is None:
            raise ValueError(f"{name} is not an E2E-protected master message "
                             f"({', '.join(self._e2e)})")
        try:
            data = m.encode({**signals, "CRC": 0, "Counter": counter}, scaling=True, padding=False, strict=True)
        except EncodeError as e:  # a value outside a signal's range: a bad value, not a bug
            raise ValueError(f"{name}: {' '.join(str(e).split())}") from None
        fid = self.frame_id(name)
        return can.Message(arbitration_id=fid, data=e2e.protect(fid, data, counter), is_extended_id=False)

    def send(self, name: str, _prime_with: dict[str, Any] | None = None,
             _on_counter: Callable[[int], None] | None = None, *, force: bool = False,
             **signals: Any) -> can.Message:
        """Send master message ``name`` with the next counter of the sequence.

        The ECU checks one alive-counter sequence across all master messages
        (docs/protocol.md).  The first frame of a session is preceded by two
        keep-alive Commands (Request None, Controller Keep) with the two counters
        before it.  Whatever counter the ECU saw last, it then accepts the real
        frame: a priming frame is accepted, or it is rejected as repeated or
        stale and becomes the resync candidate that the next one resolves.  The
        ECU counts rejected priming frames in Diagnostics RejectedCounter (at
        most 2 per session).  ``_prime_with`` is accepted for compatibility and
        ignored.  Raises :class:`EcuConflict` (and sends nothing) once two ECUs answer as
        this node, unless ``force``.
        """
        del _prime_with
        if not force:
            self._check_conflict()
        with self._tx_lock:
            if self.prime and not self._primed:
                for _ in range(PRIMING_FRAMES):
                    self._bus_send(self.encode("Command", self._counter.take(), Request=0, Controller=15))
                self._primed = True
            counter = self._counter.take()
            msg = self.encode(name, counter, **signals)
            if _on_counter is not None:
                _on_counter(counter)
            self._bus_send(msg)
            return msg

    def resync(self, *names: str) -> None:
        """Prime the next frame again (``names`` is accepted for compatibility:
        there is one sequence), e.g. after another master sent frames to this
        ECU or a frame was refused and the ECU's counter reference stayed behind."""
        del names
        with self._tx_lock:
            self._primed = False

    def _bus_send(self, msg: can.Message) -> None:
        self.bus.send(msg, timeout=self.timeout)
        self.tx_frames += 1

    def counter(self, name: str | None = None) -> int:
        """The counter that the next master frame will carry (one sequence for all)."""
        del name
        return self._counter.peek()

    def command(self, request: str | int = "None", controller: str | int = "Keep", *,
                force: bool = False) -> can.Message:
        """Send one Command (no checks, no wait).  Request None is the keep-alive.
        ``force`` sends it even when two ECUs answer as this node (:class:`EcuConflict`)."""
        req = _dbc.choice_value(self.db, "Command", "Request", request, "request")
        ctl = _dbc.choice_value(self.db, "Command", "Controller", controller, "controller")
        return self.send("Command", _prime_with={"Request": 0, "Controller": 15},
                         Request=req, Controller=ctl, force=force)

    def _check_conflict(self) -> None:
        if self.conflict is not None:
            raise EcuConflict(self.conflict)

    # ---------------------------------------------------------- mode requests
    def _mode_check(self, what: str, allowed: tuple[str, ...], timeout: float | None) -> Status:
        st = self.status(timeout=timeout)
        if st.mode not in allowed:
            fault = f" (fault {st.fault})" if st.mode == "Fault" else ""
            hint = "; reset first" if st.mode == "Fault" and what != "reset" else ""
            raise EcuRejected(f"{what} is not accepted in {st.mode.upper()}{fault}: only in "
                              f"{'/'.join(a.upper() for a in allowed)}{hint}", "State")
        return st

    def enable(self, wait: bool = True, timeout: float | None = None) -> Status | None:
        """Request RUN (valid in IDLE; a no-op in RUN) and wait for Status.Mode Run.

        Waits for INIT to end first.  Without a keep-alive (:meth:`keepalive`) the
        ECU leaves RUN again after can.master_timeout_ms (FAULT MasterTimeout)."""
        timeout = self.timeout if timeout is None else timeout
        st = self.status(timeout=timeout)
        if st.mode == "Init":
            st = self.wait_status(lambda s: s.mode != "Init", timeout, "INIT to end")
        self._mode_check("enable", ("Idle", "Run"), timeout)
        self.command("Enable")
        if not wait:
            return None
        return self.wait_mode("Run", timeout)

    def disable(self, wait: bool = True, timeout: float | None = None) -> Status | None:
        """Request IDLE (valid in RUN and IDLE) and wait for Status.Mode Idle."""
        timeout = self.timeout if timeout is None else timeout
        self._mode_check("disable", ("Run", "Idle"), timeout)
        self.command("Disable")
        return self.wait_mode("Idle", timeout) if wait else None

    def reset(self, wait: bool = True, timeout: float | None = None) -> Status | None:
        """Leave FAULT (FAULT -> INIT -> IDLE); waits until the mode is no longer Fault."""
        timeout = self.timeout if timeout is None else timeout
        self._mode_check("reset", ("Fault",), timeout)
        self.command("Reset")
        if not wait:
            return None
        return self.wait_status(lambda s: s.mode != "Fault", timeout, "FAULT to clear", fresh=True)

    def save(self, timeout: float | None = None) -> None:
        """Write the parameter set to the ECU's store (not in RUN).  The protocol has
        no acknowledgement for it; :meth:`diagnostics` RejectedState tells a refusal."""
        timeout = self.timeout if timeout is None else timeout
        self._mode_check("save", ("Init", "Idle", "Fault"), timeout)
        self.command("Save")

    def select(self, controller: str | int, wait: bool = True, timeout: float | None = None) -> Status | None:
        """Select the controller (PID, FPID, SMCPID, ASSG, PID_FF, ASSG_FF, ADRC, SMITHPID or 0..7); waits for
        Status.Controller to show it."""
        timeout = self.timeout if timeout is None else timeout
        ctl = _dbc.choice_value(self.db, "Command", "Controller", controller, "controller")
        if ctl == 15:
            raise ValueError("select needs a controller: PID, FPID, SMCPID, ASSG, PID_FF, ASSG_FF, ADRC or SMITHPID")
        name = _dbc.choice_name(self.db, "Command", "Controller", ctl)
        self.command("None", ctl)
        if not wait:
            return None
        return self.wait_status(lambda s: s.controller == name, timeout,
                                f"Status.Controller {name}", fresh=True)

    # --------------------------------------------------------------- reference
    def shape_value(self, shape: str | int) -> int:
        if isinstance(shape, str):
            shape = SHAPE_ALIASES.get(shape.strip().lower(), shape)
        return _dbc.choice_value(self.db, "Reference", "Shape", shape, "reference shape")

    def shape_name(self, shape: str | int) -> str:
        """The DBC name of a reference shape ("sine" -> "Sine")."""
        return _dbc.choice_name(self.db, "Reference", "Shape", self.shape_value(shape))

    def set_reference(self, shape: str | int, level: float | None = None, *, confirm: bool | None = None,
                      timeout: float | None = None, check_limits: bool = True) -> None:
        """Start reference shape ``shape`` (hold, step, ramp, sine, trapezoid, stream).

        ``level`` [mm] is the target of Hold, Step and Ramp (without it they take
        the ref.* parameters).  The ECU starts the shape at the next RUN tick (or
        when RUN starts).  ``confirm`` waits for Status.RefShape to show it; the
        default is to confirm only in RUN (in IDLE the shape is pending).
        ``check_limits`` refuses a level outside [mon.pos_min_mm, mon.pos_max_mm]
        (read from the ECU once) before sending it, since the ECU refuses such a
        frame without an answer."""
        timeout = self.timeout if timeout is None else timeout
        sv = self.shape_value(shape)
        name = _dbc.choice_name(self.db, "Reference", "Shape", sv)
        if level is not None:
            if name not in LEVEL_SHAPES:
                raise ValueError(f"{name} takes no level (only {', '.join(LEVEL_SHAPES)}): "
                                 "set its ref.* parameters instead")
            level = float(level)
            if not math.isfinite(level):
                raise ValueError(f"level {level} is not finite")
        sig = self.db.get_message_by_name("Reference").get_signal_by_name("Level")
        if level is not None and not (sig.minimum <= level <= sig.maximum):
            raise ValueError(f"level {level} mm outside the signal range {sig.minimum:g}..{sig.maximum:g} mm")
        if level is not None and check_limits:
            self._check_limits(level, "level", timeout)
        if confirm is None:
            st = self._status
            confirm = st is not None and st.mode == "Run"
        self.send("Reference", Shape=sv, HasLevel=0 if level is None else 1,
                  Level=0.0 if level is None else level)
        if confirm:
            try:
                self.wait_status(lambda s: s.ref_shape == name, timeout, f"Status.RefShape {name}", fresh=True)
            except EcuTimeout:
                self.resync("Reference")  # refused: the ECU's counter reference stayed behind
                raise

    def position_limits(self, timeout: float | None = None, refresh: bool = False) -> tuple[float, float]:
        """The reference window [lo, hi] mm every level, set-point and shape must lie in, read
        from the ECU once and cached (refreshed after this Ecu writes one of its parameters):
        the stroke 0..STROKE_MM, [mon.pos_min_mm, mon.pos_max_mm] and the running controller's
        [y_min_mm + REF_MARGIN_MM, y_max_mm - REF_MARGIN_MM] (the ECU's ecu_params_ref_window;
        Diagnostics page 8 WindowLo, WindowHi)."""
        if self._limits is None or refresh:
            lo = float(self.read_param(LIMIT_PARAMS[0], timeout))
            hi = float(self.read_param(LIMIT_PARAMS[1], timeout))
            ctl = int(self.read_param("task.controller", timeout))
            pfx = CONTROLLER_PREFIX[ctl] if 0 <= ctl < len(CONTROLLER_PREFIX) else "assg"
            y_min = float(self.read_param(f"{pfx}.loop.y_min_mm", timeout))
            y_max = float(self.read_param(f"{pfx}.loop.y_max_mm", timeout))
            self._limits = (max(0.0, lo, y_min + REF_MARGIN_MM), min(STROKE_MM, hi, y_max - REF_MARGIN_MM))
        return self._limits

    def _window_text(self, timeout: float | None = None) -> str:
        try:
            lo, hi = self.position_limits(timeout, refresh=True)
            where = f"[{lo:g}, {hi:g}] mm"
        except EcuError:
            where = "the reference window"
        return (f"{where}: the stroke 0..{STROKE_MM:g} mm, mon.pos_min_mm..mon.pos_max_mm and the running "
                f"controller's y_min_mm..y_max_mm, {REF_MARGIN_MM:g} mm inside")

    def _check_limits(self, mm: float, what: str, timeout: float | None) -> None:
        if not 0.0 <= mm <= STROKE_MM:
            raise ValueRefused(f"{what} {mm:g} mm outside the stroke 0..{STROKE_MM:g} mm: the ECU would refuse it")
        lo, hi = self.position_limits(timeout)
        if not lo <= mm <= hi:
            raise ValueRefused(f"{what} {mm:g} mm: the ECU would refuse it: a level must stay within "
                               + self._window_text(timeout))

    def stream_setpoint(self, mm: float, check_limits: bool = True) -> can.Message:
        """Send one streamed set-point [mm] (for the Stream shape); ``check_limits``
        as in :meth:`set_reference` (the limits are read once, then cached)."""
        mm = float(mm)
        sig = self.db.get_message_by_name("Setpoint").get_signal_by_name("Position")
        if not math.isfinite(mm) or not sig.minimum <= mm <= sig.maximum:
            raise ValueError(f"set-point {mm} mm outside {sig.minimum:g}..{sig.maximum:g} mm")
        if check_limits:
            self._check_limits(mm, "set-point", None)
        st = self.status()
        if st.mode != "Run" or st.ref_shape != "Stream":
            # the ECU refuses it (RejectedState): a set-point kept for later would move the actuator
            raise EcuRejected(f"set-point {mm:g} mm: the ECU takes set-points only while it runs the Stream shape "
                              f"(now {st.mode.upper()}, reference {st.ref_shape}): start one with "
                              "'assg-ctl run --shape stream'", "State")
        return self.send("Setpoint", Position=mm)

    # -------------------------------------------------------------- parameters
    def param_names(self) -> dict[int, str]:
        """Parameter id -> name, from the DBC."""
        return _dbc.param_table(self.db)

    def param_id(self, name_or_id: str | int) -> int:
        try:
            return _dbc.param_id(self.db, name_or_id)
        except KeyError as e:
            raise EcuError(e.args[0]) from None

    def param_kind(self, name_or_id: str | int, timeout: float | None = None) -> str:
        """The parameter's kind ("Real" or "U32"), learnt from a Read and cached."""
        pid = self.param_id(name_or_id)
        if pid not in self._kinds:
            self.read_param_full(pid, timeout=timeout)
        return self._kinds[pid]

    def read_param(self, name_or_id: str | int, timeout: float | None = None, retries: int = 1) -> float | int:
        """The value of a parameter (float for Real, int for U32)."""
        return self.read_param_full(name_or_id, timeout, retries).value

    def read_param_full(self, name_or_id: str | int, timeout: float | None = None,
                        retries: int = 1) -> ParamValue:
        pid = self.param_id(name_or_id)
        kind = self._kinds.get(pid, "Real")
        r = self._param_request(0, pid, kind, None, timeout, retries)
        if r.result == "Kind":  # the parameter has the other kind
            r = self._param_request(0, pid, "U32" if kind == "Real" else "Real", None, timeout, retries)
        self._raise_for(r, "read")
        return r

    def write_param(self, name_or_id: str | int, value: float | int, timeout: float | None = None,
                    retries: int = 1, kind: str | None = None) -> float | int:
        """Write a parameter and wait for the ECU's acknowledgement; returns the
        value in effect.  Raises :class:`ParamError` (with the Result name) if the
        ECU refuses it and :class:`EcuTimeout` if no answer comes."""
        pid = self.param_id(name_or_id)
        if kind is None:
            kind = self.param_kind(pid, timeout)
        kind = "U32" if str(kind).lower() in ("u32", "1") else "Real"
        v = _check_value(kind, value, _dbc.param_name(self.db, pid))
        r = self._param_request(1, pid, kind, v, timeout, retries)
        self._raise_for(r, "write", value)
        return r.value

    def _raise_for(self, r: ParamValue, op: str, value: Any = None) -> None:
        if r.result == "Ok":
            return
        what = f"{op} {r.param}" + (f" = {value}" if value is not None else "")
        effect = "" if r.result == "UnknownId" else f" (value in effect {_fmt(r.value)})"
        why = self._reason(r.result)
        raise ParamError(f"{what}: rejected by the ECU: {r.result}{why}{effect}", r.result, r.param, r.value)

    def _reason(self, result: str) -> str:
        """The rule a refused write broke, in words (ParamResponse Result Envelope, Infeasible)."""
        if result == "Envelope":
            return (": every shape (and, in RUN, the piston and the reference) must stay within "
                    + self._window_text())
        if result == "Infeasible":
            return (f": the sinusoid may need at most {REF_SHARE * 100:g} % of ref.v_max_mm_s (amplitude x 2 pi f) "
                    "and of ref.a_max_mm_s2 (amplitude x (2 pi f)^2)")
        return ""

    def _param_request(self, op: int, pid: int, kind: str, value: float | int | None,
                       timeout: float | None, retries: int) -> ParamValue:
        timeout = self.timeout if timeout is None else timeout
        kv = 1 if kind == "U32" else 0
        sig: dict[str, Any] = {"Op": op, "Kind": kv, "ParamId": pid}
        if kv:
            sig["ValueU32"] = int(value or 0)
        else:
            sig["ValueReal"] = float(value or 0.0)
        prime = {"Op": 0, "Kind": kv, "ParamId": pid, ("ValueU32" if kv else "ValueReal"): 0}
        name = _dbc.param_name(self.db, pid)
        for attempt in range(retries + 1):
            slot: list[_Pending] = []

            def register(counter: int) -> None:
                p = _Pending((counter, op, pid))
                with self._cond:
                    self._pending[p.key] = p
                slot.append(p)

            self.send("ParamRequest", _prime_with=prime, _on_counter=register, **sig)
            p = slot[0]
            try:
                answered = p.event.wait(timeout)
                self._check_conflict()
                if answered:
                    resp = p.response or {}
                    result = _dbc.choice_name(self.db, "ParamResponse", "Result", resp["Result"])
                    rkind = "U32" if resp["Kind"] == 1 else "Real"
                    val = resp.get("ValueU32" if rkind == "U32" else "ValueReal")
                    if rkind == "U32":
                        val = int(val)
                    if result in ("Ok", "Range", "Rejected", "State", "Envelope", "Infeasible") or \
                            (result == "Kind" and rkind != kind):
                        self._kinds[pid] = rkind
                    if result != "Ok":
                        # a refused request does not move the ECU's counter reference: prime the next
                        self.resync("ParamRequest")
                    elif op == 1 and pid in self._limit_ids:
                        self._limits = None
                    return ParamValue(name, pid, rkind, val, result, p.timestamp)
                self.resync("ParamRequest")  # lost or refused by the E2E checks
            finally:
                with self._cond:
                    self._pending.pop(p.key, None)
        opn = "write" if op else "read"
        raise EcuTimeout(f"{opn} {name}: no ParamResponse from node {self.node} within {timeout:g} s"
                         + (f" ({retries + 1} tries)" if retries else ""))

    # --------------------------------------------------------------- receiving
    def _on_frame(self, msg: can.Message) -> None:
        if msg.is_error_frame or msg.is_remote_frame:
            return
        f = self._ids.lookup(msg.arbitration_id, msg.is_extended_id)
        if f is None or _dbc.ECU not in f.message.senders:
            return  # another node, our own frames (udp_multicast loops them back), unknown
        try:
            sig = f.message.decode(bytes(msg.data), decode_choices=False, scaling=True)
        except Exception:  # wrong DLC, bad multiplexer value, ...
            self.rx_decode_errors += 1
            return
        name = f.message.name
        ts = msg.timestamp or time.time()
        with self._cond:
            self.rx_frames += 1
            sample = Sample(name, ts, sig, self.telemetry.counts.get(name, 0) + 1)
            self.telemetry._put(sample)
            if name == "Status":
                self._status = self._make_status(sig, ts)
                self._status_seq += 1
                twins = self._ticks.add(self.node, int(sig["Tick"]))
                if twins is not None and self.conflict is None:
                    self.conflict = twins
                    for pend in self._pending.values():
                        pend.event.set()
            elif name == "Diagnostics":
                self._diag_seq += 1
                self._diag[int(sig["Page"])] = (self._diag_seq, sig)
            elif name == "ParamResponse":
                key = (int(sig["Counter"]), int(sig["Op"]), int(sig["ParamId"]))
                p = self._pending.get(key)
                if p is not None and p.response is None:
                    p.response, p.timestamp = sig, ts
                    p.event.set()
            self._cond.notify_all()
            subs = list(self._subscribers)
            cbs = list(self._callbacks)
        for q, names in subs:
            if names is None or name in names:
                try:
                    q.put_nowait(sample)
                except queue.Full:
                    self.rx_dropped += 1
        for cb in cbs:
            cb(sample)

    def _make_status(self, sig: dict[str, Any], ts: float) -> Status:
        cn = lambda s: _dbc.choice_name(self.db, "Status", s, sig[s])  # noqa: E731
        return Status(mode=cn("Mode"), controller=cn("Controller"), ref_shape=cn("RefShape"),
                      sensor_valid=bool(sig["SensorValid"]), master_alive=bool(sig["MasterAlive"]),
                      fault=cn("Fault"), fault_code=int(sig["Fault"]), tick=int(sig["Tick"]), timestamp=ts,
                      ref_limited=bool(sig.get("RefLimited", 0)))

    def status(self, timeout: float | None = None, fresh: bool = False) -> Status:
        """The latest Status (``fresh``: the next one), waiting up to ``timeout`` for it."""
        timeout = self.timeout if timeout is None else timeout
        with self._cond:
            start = self._status_seq if fresh else 0
            ok = self._cond.wait_for(lambda: self.conflict is not None or (
                self._status_seq > start and self._status is not None), timeout)
            self._check_conflict()
            if not ok:
                raise EcuTimeout(f"no Status from node {self.node} (id 0x{self.frame_id('Status'):03X}) "
                                 f"within {timeout:g} s: is the ECU on the bus?")
            assert self._status is not None
            return self._status

    def wait_status(self, pred: Callable[[Status], bool], timeout: float | None = None,
                    what: str = "the expected status", fresh: bool = False) -> Status:
        """Wait for a Status that satisfies ``pred``; ``fresh`` ignores the ones
        received before the call.  Raises :class:`EcuFault` at once if the ECU goes
        to FAULT while waiting (it was not in FAULT before and ``pred`` rejects it)."""
        timeout = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + timeout
        with self._cond:
            seen = self._status_seq if fresh else 0
            before = self._status.mode if self._status is not None else None
            while True:
                self._check_conflict()
                st = self._status
                if self._status_seq > seen and st is not None:
                    seen = self._status_seq
                    if pred(st):
                        return st
                    if st.mode == "Fault" and before not in (None, "Fault"):
                        raise EcuFault(f"ECU went to FAULT ({st.fault}) while waiting for {what}", st.fault)
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
        st = self._status
        if st is None:
            raise EcuTimeout(f"no Status from node {self.node} within {timeout:g} s: is the ECU on the bus?")
        raise EcuTimeout(f"timeout after {timeout:g} s waiting for {what} (last status: mode {st.mode}, "
                         f"controller {st.controller}, reference {st.ref_shape}, fault {st.fault})")

    def wait_mode(self, mode: str, timeout: float | None = None) -> Status:
        """Wait for a (fresh) Status with Mode ``mode`` (Init, Idle, Run, Fault)."""
        want = {m.lower(): m for m in MODES}.get(str(mode).lower())
        if want is None:
            raise ValueError(f"unknown mode {mode!r}: one of {', '.join(MODES)}")
        return self.wait_status(lambda s: s.mode == want, timeout, f"mode {want.upper()}", fresh=True)

    def diagnostics(self, timeout: float | None = None, fresh: bool = False) -> dict[str, int | float]:
        """The Diagnostics counters (all ten pages merged; ``fresh``: pages
        received after the call).  The ECU sends them every can.diag_ms (1 s).
        Page 4 has RxDropped: frames the ECU's driver or kernel dropped before
        the ECU could read them (docs/can.md, "Frame loss"); page 9 the
        parameter store at start-up (StoreFailedPages: the pages that fell back
        to their defaults for an error) and ResetCause."""
        timeout = 2.5 if timeout is None else timeout
        with self._cond:
            start = self._diag_seq if fresh else 0
            need = set(DIAG_PAGES)

            def have() -> bool:
                return all(p in self._diag and self._diag[p][0] > start for p in need)

            ok = self._cond.wait_for(lambda: self.conflict is not None or have(), timeout)
            self._check_conflict()
            if not ok:
                got = sorted(p for p in need if p in self._diag and self._diag[p][0] > start)
                raise EcuTimeout(f"no complete Diagnostics (pages 0-{max(DIAG_PAGES)}) from node {self.node} within "
                                 f"{timeout:g} s (got pages {got})")
            out: dict[str, int | float] = {}
            for p in sorted(need):
                # counters as int; the scaled values (RefWorst, WindowLo, WindowHi [mm]) as they are
                out.update({k: int(v) if float(v).is_integer() else float(v)
                            for k, v in self._diag[p][1].items() if k != "Page"})
            return out

    def heartbeat(self) -> str | None:
        """The state of the latest Heartbeat (BootUp, Stopped, Operational, PreOperational)."""
        s = self.telemetry.latest("Heartbeat")
        return None if s is None else _dbc.choice_name(self.db, "Heartbeat", "State", s.signals["State"])

    def subscribe(self, names: list[str] | tuple[str, ...] | None = None, maxsize: int = 100_000) -> queue.Queue:
        """A queue that receives a :class:`Sample` for every frame of ``names``
        (default: every ECU message).  Frames are dropped (``rx_dropped``) when full."""
        q: queue.Queue = queue.Queue(maxsize)
        with self._cond:
            self._subscribers.append((q, None if names is None else frozenset(names)))
        return q

    def unsubscribe(self, q: queue.Queue) -> None:
        with self._cond:
            self._subscribers = [(x, n) for x, n in self._subscribers if x is not q]

    def add_callback(self, fn: Callable[[Sample], None]) -> None:
        """Call ``fn(sample)`` from the receive thread for every ECU frame (keep it short)."""
        with self._cond:
            self._callbacks.append(fn)

    # --------------------------------------------------------------- keep-alive
    def start_keepalive(self, period: float = 0.1) -> None:
        """Send Command(Request None, Controller Keep) every ``period`` s from a thread.

        A thread rather than a python-can cyclic task: every frame needs the next
        counter and a new CRC, and a cyclic task repeats fixed data (modify_data
        would have to be called once per period anyway)."""
        if period <= 0:
            raise ValueError("keep-alive period must be > 0")
        if self._ka_thread is not None and self._ka_thread.is_alive():
            self._ka_period = period
            return
        self._ka_period = period
        self._ka_stop.clear()
        self._ka_thread = threading.Thread(target=self._keepalive_loop, name=f"assg-keepalive-{self.node}",
                                           daemon=True)
        self._ka_thread.start()

    def stop_keepalive(self) -> None:
        t = self._ka_thread
        if t is None:
            return
        self._ka_stop.set()
        if t is not threading.current_thread():
            t.join(timeout=2.0)
        self._ka_thread = None

    @property
    def keepalive_running(self) -> bool:
        return self._ka_thread is not None and self._ka_thread.is_alive()

    @contextlib.contextmanager
    def keepalive(self, period: float = 0.1) -> Iterator["Ecu"]:
        """``with ecu.keepalive(): ...``: keep-alive frames while in the block."""
        was = self.keepalive_running
        self.start_keepalive(period)
        try:
            yield self
        finally:
            if not was:
                self.stop_keepalive()

    def _keepalive_loop(self) -> None:
        nxt = time.monotonic()
        while not self._ka_stop.is_set():
            try:
                self.command("None", "Keep")
            except Exception as e:  # a full TX queue must not end the keep-alive
                self.keepalive_errors += 1
                self.last_keepalive_error = e
            nxt += self._ka_period
            now = time.monotonic()
            if nxt < now:  # late (e.g. the bus blocked): no burst to catch up
                nxt = now
            self._ka_stop.wait(nxt - now)


# ------------------------------------------------------------------ helpers
def _check_value(kind: str, value: Any, name: str) -> float | int:
    if kind == "U32":
        if isinstance(value, str):
            value = int(value, 0)
        if isinstance(value, float):
            if not value.is_integer():
                raise ValueError(f"{name} is an integer (U32) parameter: {value} is not a whole number")
            value = int(value)
        value = int(value)
        if not 0 <= value <= 0xFFFFFFFF:
            raise ValueError(f"{name}: {value} outside the U32 range 0..4294967295")
        return value
    v = float(value)
    try:
        struct.pack("<f", v)
    except OverflowError:
        raise ValueError(f"{name}: {value} does not fit a float32") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: {value} is not a parameter value (a Real parameter is a finite float32)")
    return v


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.7g}"
    return str(v)


def format_value(v: Any) -> str:
    """A parameter value as the CLI prints it (float32 precision for Real)."""
    return _fmt(v)
