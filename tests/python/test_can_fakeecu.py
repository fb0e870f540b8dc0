"""A small fake assg ECU for the CAN tool tests, and tests of the fake itself.

It is written from the protocol description (docs/can.md, firmware/can/assg.dbc),
independently of assg_tools.can: its own bit-by-bit CRC-8 and its own counter
rule, so that a frame the tools send is checked, not just echoed.  cantools
decodes the signals (the DBC is the reference).  Other test modules import it:
``from test_can_fakeecu import FakeEcu``.
"""

from __future__ import annotations

import struct
import threading
import time
import uuid
from pathlib import Path

import can
import cantools
import pytest

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "firmware" / "can" / "assg.dbc"

MODES = {"Init": 0, "Idle": 1, "Run": 2, "Fault": 3}
REQ_NONE, REQ_ENABLE, REQ_DISABLE, REQ_RESET, REQ_SAVE = range(5)
RES_OK, RES_UNKNOWN, RES_RANGE, RES_KIND, RES_STATE, RES_REJECTED = range(6)
HB = {"Init": 127, "Idle": 127, "Run": 5, "Fault": 4}

# integer (U32) parameters of the firmware's table; the rest are Real
U32_PARAMS = {"task.period_us", "task.controller", "task.init_samples", "mon.stuck_ms", "mon.follow_ms",
              "mon.overrun_limit", "ref.mode", "ref.stream_timeout_ms", "assg.sgp.gm1_n",
              "assg.sgp.gm2_n", "can.node_id", "can.master_timeout_ms", "can.telem_fast_ms",
              "can.telem_ctl_ms", "can.status_ms", "can.heartbeat_ms", "can.diag_ms"}
RANGES = {"assg.pid.kp": (0.0, 50.0), "mon.pos_min_mm": (-10.0, 500.0), "mon.pos_max_mm": (0.0, 600.0),
          "task.period_us": (100, 100000)}
DEFAULTS = {"assg.pid.kp": 2.5, "mon.pos_min_mm": 0.0, "mon.pos_max_mm": 500.0, "task.period_us": 1000,
            "can.master_timeout_ms": 500, "ref.sine_amplitude_mm": 100.0, "task.controller": 3,
            **{f"{c}.loop.y_min_mm": -10.0 for c in ("pid", "fpid", "smcpid", "assg")},
            **{f"{c}.loop.y_max_mm": 510.0 for c in ("pid", "fpid", "smcpid", "assg")}}


def crc8_bitwise(data: bytes) -> int:
    crc = 0
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def unique_channel() -> str:
    return f"assg-test-{uuid.uuid4().hex[:10]}"


class FakeEcu:
    """The ECU's protocol layer on a python-can bus (no control loop: the
    "position" follows the reference)."""

    E2E = ("Command", "Reference", "Setpoint", "ParamRequest")

    def __init__(self, channel: str, node: int = 1, *, interface: str = "virtual", status_period: float = 0.02,
                 telem_period: float | None = 0.02, diag_period: float = 0.1, master_timeout: float = 0.5,
                 init_time: float = 0.0, answer_params: bool = True,
                 resync_first: bool = False) -> None:
        # resync_first: a frame with candidate + 1 is accepted even if it repeats the
        # reference (the protocol text allows both readings; the tools must work with both)
        self.resync_first = resync_first
        self.db = cantools.database.load_file(str(DBC))
        self.node = node
        self.bus = can.Bus(interface=interface, channel=channel)
        self.by_id = {m.frame_id - 1 + node: m for m in self.db.messages}
        table = self.db.get_message_by_name("ParamRequest").get_signal_by_name("ParamId").choices
        self.names = {int(k): str(v) for k, v in table.items()}
        self.params: dict[int, list] = {}
        for pid, name in self.names.items():
            kind = 1 if name in U32_PARAMS else 0
            lo, hi = RANGES.get(name, (0, 10**6) if kind else (-1e6, 1e6))
            self.params[pid] = [kind, DEFAULTS.get(name, 0 if kind else 0.0), lo, hi]
        self.mode = "Init" if init_time > 0 else "Idle"
        self.init_until = time.monotonic() + init_time
        self.controller = 3
        self.ref_shape = 0
        self.pending_shape: int | None = None
        self.reference = 250.0
        self.fault = 0
        self.tick = 0
        self.master_timeout = master_timeout
        self.last_master = time.monotonic()
        self.master_alive = False
        self.rejected = {k: 0 for k in ("length", "crc", "counter", "range", "state", "format")}
        # one alive-counter sequence for all master frames (docs/protocol.md)
        self.counters: dict[str, dict] = {"seq": {"ref": None, "cand": None}}
        self.accepted: list[tuple[str, dict]] = []
        self.rejects: list[tuple[str, str]] = []
        self.answer_params = answer_params
        self.saves = 0
        self.tx_frames = 0
        self.rx_dropped = 0  # Diagnostics page 4 RxDropped (a test may set it)
        # Diagnostics pages 5 and 6 (a test may set them): a virtual bus, no clock tree
        self.link5 = dict(Tec=0, Rec=0, BusOffs=0, TxDropped=0, ErrCountsValid=0, ClockSource=3, ClockFail=0)
        # Diagnostics page 9 (a test may set it): a RAM store without counters of its own, a power-on
        self.store9 = dict(StoreFailedPages=0, StoreIoErrors=0, StoreCrcErrors=0, StoreForeign=0, StoreInvalid=0,
                           StoreBadRecords=0, StoreFlashErrors=0, ResetCause=0, StoreStatsValid=0, SaveIoErrors=0)
        self.link6 = dict(TxErrors=0, BusErrors=0, WarningEntries=0, PassiveEntries=0, LastErrorCode=0,
                          ErrDetailValid=0)
        self.lock = threading.RLock()
        self.status_period, self.telem_period, self.diag_period = status_period, telem_period, diag_period
        self._stop = threading.Event()
        self.notifier = can.Notifier(self.bus, [self._on_frame], timeout=0.05)
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    # ---------------------------------------------------------------- helpers
    def close(self) -> None:
        self._stop.set()
        self.thread.join(2)
        self.notifier.stop()
        self.bus.shutdown()

    def __enter__(self) -> "FakeEcu":
        return self

    def __exit__(self, *a) -> None:
        self.close()

    def tx(self, name: str, **sig) -> None:
        m = self.db.get_message_by_name(name)
        data = m.encode(sig, strict=True)
        self.bus.send(can.Message(arbitration_id=m.frame_id - 1 + self.node, data=data, is_extended_id=False))
        self.tx_frames += 1

    def reject(self, name: str, reason: str) -> bool:
        self.rejected[reason] += 1
        self.rejects.append((name, reason))
        return False

    def set_mode(self, mode: str, fault: int = 0) -> None:
        with self.lock:
            self.mode = mode
            self.fault = fault

    def param(self, name: str):
        pid = next(k for k, v in self.names.items() if v == name)
        return self.params[pid][1]

    def wait_for(self, pred, timeout: float = 2.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.005)  # the poll interval of a wait for a condition, with a timeout
        return False

    # ------------------------------------------------------------------- rx
    def _counter_check(self, name: str, c: int) -> bool:
        """The E2E counter rule; a rejected counter becomes the resync candidate
        (stale ones; repeated ones too with resync_first, as the C firmware does).
        Nothing is committed here: only an accepted frame moves the reference."""
        st = self.counters["seq"]
        if c == 15:
            return False
        if st["ref"] is None:
            return True
        d = (c - st["ref"]) % 15
        if 1 <= d <= 3:
            return True
        resync = st["cand"] is not None and (c - st["cand"]) % 15 == 1
        if resync and (d != 0 or self.resync_first):
            return True
        if d != 0 or self.resync_first:
            st["cand"] = c
        return False

    def _on_frame(self, msg: can.Message) -> None:
        with self.lock:
            self._handle(msg)

    def _handle(self, msg: can.Message) -> None:
        m = self.by_id.get(msg.arbitration_id)
        if m is None or m.name not in self.E2E:
            return
        if msg.is_extended_id or msg.is_remote_frame:
            self.reject(m.name, "format")
            return
        data = bytes(msg.data)
        if len(data) != m.length:
            self.reject(m.name, "length")
            return
        did = bytes((msg.arbitration_id & 0xFF, msg.arbitration_id >> 8))
        if data[0] != crc8_bitwise(did + data[1:]):
            self.reject(m.name, "crc")
            return
        c = data[1] & 0x0F
        if not self._counter_check(m.name, c):
            self.reject(m.name, "counter")
            return
        sig = m.decode(data, decode_choices=False)
        if getattr(self, "_rx_" + m.name)(sig):     # content accepted: commit the counter
            self.counters["seq"]["ref"], self.counters["seq"]["cand"] = c, None
            self.last_master = time.monotonic()
            self.accepted.append((m.name, sig))

    def _rx_Command(self, s: dict) -> bool:
        req, ctl = s["Request"], s["Controller"]
        if ctl != 15 and ctl > 3 or req > REQ_SAVE:
            return self.reject("Command", "range")
        ok_modes = {REQ_NONE: ("Init", "Idle", "Run", "Fault"), REQ_ENABLE: ("Idle", "Run"),
                    REQ_DISABLE: ("Run", "Idle"), REQ_RESET: ("Fault",), REQ_SAVE: ("Init", "Idle", "Fault")}
        if self.mode not in ok_modes[req]:
            return self.reject("Command", "state")
        if ctl != 15:
            self.controller = ctl
        if req == REQ_ENABLE and self.mode == "Idle":
            self.mode = "Run"
            if self.pending_shape is not None:
                self.ref_shape, self.pending_shape = self.pending_shape, None
        elif req == REQ_DISABLE:
            self.mode = "Idle"
        elif req == REQ_RESET:
            self.mode, self.fault = "Init", 0
            self.init_until = time.monotonic() + 0.05
        elif req == REQ_SAVE:
            self.saves += 1
        return True

    def _level_ok(self, mm: float) -> bool:
        return self.param("mon.pos_min_mm") <= mm <= self.param("mon.pos_max_mm")

    def _rx_Reference(self, s: dict) -> bool:
        if s["Shape"] > 5 or (s["HasLevel"] and not self._level_ok(s["Level"])):
            return self.reject("Reference", "range")
        if s["HasLevel"]:
            self.reference = s["Level"]
        if self.mode == "Run":
            self.ref_shape = s["Shape"]
        else:
            self.pending_shape = s["Shape"]
        return True

    def _rx_Setpoint(self, s: dict) -> bool:
        if not self._level_ok(s["Position"]):
            return self.reject("Setpoint", "range")
        self.reference = s["Position"]
        return True

    def _rx_ParamRequest(self, s: dict) -> bool:
        """Answers every request that passed E2E; only an Ok one is accepted (moves the counter)."""
        pid, op, kind = s["ParamId"], s["Op"], s["Kind"]
        p = self.params.get(pid)
        if p is None:
            res, rkind, val = RES_UNKNOWN, kind, 0
        else:
            rkind = p[0]
            if op == 1 and kind != p[0]:     # a Read answers in the parameter's kind
                res = RES_KIND
            elif op == 1:
                v = s["ValueU32"] if kind else s["ValueReal"]
                if self.names[pid] == "task.period_us" and self.mode == "Run":
                    res = RES_STATE
                elif not p[2] <= v <= p[3]:
                    res = RES_RANGE
                else:
                    p[1] = v if kind else struct.unpack("<f", struct.pack("<f", v))[0]
                    res = RES_OK
            else:
                res = RES_OK
            val = p[1]
        if res != RES_OK:
            self.reject("ParamRequest", "range" if res != RES_STATE else "state")
        if self.answer_params:
            sig = {"Result": res, "Counter": s["Counter"], "Op": op, "Kind": rkind, "ParamId": pid}
            sig["ValueU32" if rkind else "ValueReal"] = int(val) if rkind else float(val)
            self.tx("ParamResponse", **sig)
        return res == RES_OK

    # ------------------------------------------------------------------- tx
    def _loop(self) -> None:
        t_status = t_tel = t_diag = t_hb = time.monotonic()
        while not self._stop.wait(0.005):
            now = time.monotonic()
            with self.lock:
                self.tick += 5
                if self.mode == "Init" and now >= self.init_until:
                    self.mode = "Idle"
                self.master_alive = now - self.last_master < self.master_timeout
                if self.mode == "Run" and not self.master_alive:
                    self.mode, self.fault = "Fault", 9
                if now >= t_status:
                    t_status = now + self.status_period
                    self.tx("Status", Mode=MODES[self.mode], Controller=self.controller, RefShape=self.ref_shape,
                            SensorValid=1, MasterAlive=int(self.master_alive), RefLimited=0, Fault=self.fault,
                            Tick=self.tick)
                if self.telem_period and now >= t_tel:
                    t_tel = now + self.telem_period
                    pos = self.reference - 0.05
                    self.tx("TelemetryFast", Reference=self.reference, Position=pos, Error=0.05,
                            MotorCmd=12.5 if self.mode == "Run" else 0.0)
                    self.tx("ControlGains", Kp=float(self.param("assg.pid.kp")), Ki=1.0)
                    self.tx("ControlSliding", Kd=0.01, Sliding=0.001)
                    self.tx("ControlPredictor", Delta=0.5, Prediction=pos)
                    self.tx("Pressures", HeadSide=20.0, RodSide=15.0, LoadForce=-12.5)
                if now >= t_diag:
                    t_diag = now + self.diag_period
                    r = self.rejected
                    self.tx("Diagnostics", Page=0, RejectedLength=r["length"], RejectedCrc=r["crc"],
                            RejectedCounter=r["counter"])
                    self.tx("Diagnostics", Page=1, RejectedRange=r["range"], RejectedState=r["state"],
                            RejectedFormat=r["format"])
                    self.tx("Diagnostics", Page=2, Overruns=0, MasterTimeouts=0)
                    self.tx("Diagnostics", Page=3, TxFrames=self.tx_frames, TxFailed=0)
                    self.tx("Diagnostics", Page=4, RxDropped=self.rx_dropped, RxErrors=0, LinkState=3)
                    self.tx("Diagnostics", Page=5, **self.link5)
                    self.tx("Diagnostics", Page=6, **self.link6)
                    self.tx("Diagnostics", Page=7, RefLimitedTicks=0, RefWorst=0.0, RefShapeLimited=0)
                    self.tx("Diagnostics", Page=8, RejectSource=0, RejectReason=0, RejectParam=0xFFFF,
                            WindowLo=0.0, WindowHi=500.0)
                    self.tx("Diagnostics", Page=9, **self.store9)
                if now >= t_hb:
                    t_hb = now + 0.2
                    self.tx("Heartbeat", State=HB[self.mode])


# ------------------------------------------------------------ tests of the fake
def test_fake_crc_matches_published_vectors():
    assert crc8_bitwise(b"123456789") == 0x37
    for counter, want in ((0, 0xCC), (1, 0x91), (2, 0x76)):
        assert crc8_bitwise(bytes((0x23, 0x01, counter)) + bytes(6)) == want


def test_fake_rejects_bad_crc_and_answers_status():
    ch = unique_channel()
    with FakeEcu(ch) as fake, can.Bus(interface="virtual", channel=ch) as bus:
        bus.send(can.Message(arbitration_id=0x101, data=bytes(4), is_extended_id=False))  # CRC wrong
        bus.send(can.Message(arbitration_id=0x101, data=bytes(3), is_extended_id=False))  # DLC 3
        assert fake.wait_for(lambda: fake.rejected["crc"] == 1 and fake.rejected["length"] == 1)
        msg = bus.recv(1.0)
        while msg is not None and msg.arbitration_id != 0x241:
            msg = bus.recv(1.0)
        assert msg is not None
        assert fake.db.decode_message(msg.arbitration_id, msg.data)["Mode"] == "Idle"


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__, "-q"])
