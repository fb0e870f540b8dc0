"""The Ecu API against the fake ECU on python-can's virtual bus."""

from __future__ import annotations

import time

import can
import cantools
import pytest

from assg_tools.can import Ecu, EcuFault, EcuRejected, EcuTimeout, ParamError, e2e
from assg_tools.can.dbc import IdMap, load_db, node_frame_id
from test_can_fakeecu import DBC, FakeEcu, crc8_bitwise, unique_channel


@pytest.fixture
def chan():
    return unique_channel()


def open_pair(chan, node=1, **fake_kw):
    fake = FakeEcu(chan, node=node, **fake_kw)
    bus = can.Bus(interface="virtual", channel=chan)
    ecu = Ecu(bus, node=node, dbc=str(DBC), timeout=0.5)
    return fake, bus, ecu


def close_pair(fake, bus, ecu):
    ecu.close()
    bus.shutdown()
    fake.close()


@pytest.fixture
def pair(chan):
    fake, bus, ecu = open_pair(chan)
    yield fake, ecu
    close_pair(fake, bus, ecu)


# ------------------------------------------------------------------ E2E unit
def test_crc_check_value_and_vectors():
    assert e2e.crc8(b"123456789") == 0x37
    for c, want in ((0, 0xCC), (1, 0x91), (2, 0x76)):
        frame = e2e.protect(0x0123, bytes(8), c)
        assert frame[0] == want and frame[1] == c
        assert e2e.crc_ok(0x0123, frame)


def test_counter_wraps_14_to_0():
    ac = e2e.AliveCounter(13)
    assert [ac.take() for _ in range(4)] == [13, 14, 0, 1]
    assert e2e.counter_delta(0, 14) == 1
    with pytest.raises(ValueError):
        e2e.protect(0x101, bytes(4), 15)


def test_counter_check_rule():
    chk = e2e.CounterCheck()
    assert chk.check(5) == "ok"          # first frame
    assert chk.check(5) == "repeated"
    assert chk.check(8) == "ok"          # delta 3
    assert chk.check(13) == "stale"      # delta 5 -> candidate 13
    assert chk.check(13 + 1) == "ok"     # candidate + 1 resyncs
    assert chk.check(0) == "ok"          # 14 -> 0 is delta 1
    assert chk.check(15) == "invalid"


def test_encoding_matches_cantools_encode_message():
    db = cantools.database.load_file(str(DBC))
    with can.Bus(interface="virtual", channel=unique_channel()) as bus, Ecu(bus, dbc=str(DBC)) as ecu:
        cases = [("Command", {"Request": 1, "Controller": 3}),
                 ("Reference", {"Shape": 1, "HasLevel": 1, "Level": 300.0}),
                 ("Setpoint", {"Position": 123.4567}),
                 ("ParamRequest", {"Op": 1, "Kind": 0, "ParamId": 73, "ValueReal": 2.75}),
                 ("ParamRequest", {"Op": 1, "Kind": 1, "ParamId": 112, "ValueU32": 750})]
        for name, sig in cases:
            for counter in (0, 7, 14):
                msg = ecu.encode(name, counter, **sig)
                ref = bytearray(db.encode_message(name, {**sig, "CRC": 0, "Counter": counter}))
                fid = db.get_message_by_name(name).frame_id
                ref[0] = crc8_bitwise(bytes((fid & 0xFF, fid >> 8)) + bytes(ref[1:]))
                assert msg.arbitration_id == fid and not msg.is_extended_id
                assert bytes(msg.data) == bytes(ref), (name, counter)
                back = db.decode_message(fid, msg.data, decode_choices=False)
                assert back["Counter"] == counter


def test_node_translation():
    db = load_db(str(DBC))
    ids = IdMap(db)
    assert node_frame_id(0x101, 3) == 0x103
    assert ids.lookup(0x243).name == "Status" and ids.lookup(0x243).node == 3
    assert ids.lookup(0x71F).node == 31
    with can.Bus(interface="virtual", channel=unique_channel()) as bus, Ecu(bus, node=3, dbc=str(DBC)) as ecu:
        for m in db.messages:
            assert ecu.frame_id(m.name) == m.frame_id + 2
        msg = ecu.encode("Command", 0, Request=0, Controller=15)
        assert msg.arbitration_id == 0x103
        # the CRC covers the node's own id
        assert msg.data[0] == crc8_bitwise(bytes((0x03, 0x01)) + bytes(msg.data[1:]))


def test_node3_talks_to_node3_only(chan):
    fake3, bus, ecu3 = open_pair(chan, node=3)
    fake1 = FakeEcu(chan, node=1)
    try:
        fake1.set_mode("Fault", 9)
        assert ecu3.status().mode == "Idle"           # node 1's FAULT is not node 3's
        ecu3.write_param("assg.pid.kp", 4.0)
        assert fake3.param("assg.pid.kp") == 4.0 and fake1.param("assg.pid.kp") == 2.5
        assert not fake1.accepted and not fake1.rejects
    finally:
        fake1.close()
        close_pair(fake3, bus, ecu3)


# ---------------------------------------------------------------- commands
def test_frames_pass_the_fake_ecu_checks(pair):
    fake, ecu = pair
    ecu.select("PID")
    ecu.set_reference("step", level=300.0)
    with pytest.raises(EcuRejected, match="only while it runs the Stream shape"):
        ecu.stream_setpoint(250.0)  # IDLE: the ECU would refuse it (issue 25)
    ecu.read_param("assg.pid.kp")
    for _ in range(21):
        ecu.command()
    assert fake.wait_for(lambda: len(fake.accepted) >= 24)
    assert fake.rejects == []
    assert fake.controller == 0 and fake.pending_shape == 1 and fake.reference == 300.0


def test_counter_wrap_accepted_by_fake(pair):
    fake, ecu = pair
    for _ in range(40):  # > 2 wraps of 0..14
        ecu.command()
    assert fake.wait_for(lambda: sum(1 for n, _ in fake.accepted if n == "Command") == 42)  # + priming
    counters = [s["Counter"] for n, s in fake.accepted if n == "Command"]
    assert counters[:17] == list(range(15)) + [0, 1]
    assert fake.rejects == []


@pytest.mark.parametrize("resync_first", [False, True])
def test_new_session_is_primed(chan, resync_first):
    """A second session starts its counters at 0 again: the priming frames make
    the ECU accept its first real frame whatever it saw last."""
    fake, bus, ecu = open_pair(chan, resync_first=resync_first)
    try:
        ecu.command()                       # session 1: counters 0, 1 (priming), 2
        for start_gap in range(15):
            for _ in range(start_gap):
                ecu.command()
            bus2 = can.Bus(interface="virtual", channel=chan)
            with Ecu(bus2, dbc=str(DBC), timeout=0.5) as other:
                n0 = len(fake.accepted)
                other.command("None", "SMCPID")
                assert fake.wait_for(lambda: fake.controller == 2), start_gap
                assert len(fake.accepted) > n0
            bus2.shutdown()
            ecu.resync()                    # the first session, after the other one
            ecu.command("None", "ASSG")
            assert fake.wait_for(lambda: fake.controller == 3)
    finally:
        close_pair(fake, bus, ecu)


def test_enable_disable_and_keepalive(chan):
    fake, bus, ecu = open_pair(chan, master_timeout=0.15)
    try:
        with ecu.keepalive(period=0.03):
            st = ecu.enable()
            assert st.mode == "Run"
            time.sleep(0.4)                 # the thing under test: > master timeout, the keep-alive holds RUN
            assert ecu.status(fresh=True).mode == "Run"
            assert ecu.status().master_alive
            ecu.disable()
        assert ecu.status(fresh=True).mode == "Idle"
        assert not ecu.keepalive_running
        # without a keep-alive the ECU times out
        ecu.enable()
        with pytest.raises(EcuFault) as ei:
            ecu.wait_mode("Idle", timeout=1.0)
        assert ei.value.fault == "MasterTimeout"
        assert ecu.status().fault == "MasterTimeout"
        with pytest.raises(EcuRejected, match="not accepted in FAULT.*MasterTimeout"):
            ecu.enable()
        st = ecu.reset()
        assert st.mode in ("Init", "Idle")
        assert ecu.wait_status(lambda s: s.mode == "Idle", 1.0).mode == "Idle"
    finally:
        close_pair(fake, bus, ecu)


def test_mode_rules(pair):
    fake, ecu = pair
    with pytest.raises(EcuRejected, match="reset is not accepted in IDLE") as ei:
        ecu.reset()
    assert ei.value.result == "State"
    ecu.save()
    assert fake.wait_for(lambda: fake.saves == 1)
    with ecu.keepalive():
        ecu.enable()
        with pytest.raises(EcuRejected, match="save is not accepted in RUN"):
            ecu.save()
        ecu.enable()                        # RUN: a no-op
        ecu.set_reference("sine")           # confirmed through Status.RefShape in RUN
        assert ecu.status().ref_shape == "Sine"
        ecu.select("FPID")
        assert ecu.status().controller == "FPID"
        ecu.disable()
    assert fake.rejects == []


def test_enable_waits_for_init(chan):
    fake, bus, ecu = open_pair(chan, init_time=0.2)
    try:
        assert ecu.status().mode == "Init"
        with ecu.keepalive():
            assert ecu.enable(timeout=1.0).mode == "Run"
            ecu.disable()
    finally:
        close_pair(fake, bus, ecu)


def test_reference_arguments(pair):
    fake, ecu = pair
    with pytest.raises(ValueError, match="Sine takes no level"):
        ecu.set_reference("sine", level=10.0)
    with pytest.raises(ValueError, match="unknown reference shape"):
        ecu.set_reference("square")
    with pytest.raises(ValueError, match="outside"):
        ecu.set_reference("hold", level=5000.0)
    ecu.set_reference("trap")
    assert fake.wait_for(lambda: fake.pending_shape == 4)


# -------------------------------------------------------------- parameters
def test_param_read_write_ack(pair):
    fake, ecu = pair
    assert ecu.read_param("assg.pid.kp") == 2.5
    assert ecu.param_kind("assg.pid.kp") == "Real"
    assert ecu.write_param("assg.pid.kp", 3.3) == pytest.approx(3.3, rel=1e-7)
    assert fake.param("assg.pid.kp") == pytest.approx(3.3, rel=1e-7)
    # an integer parameter: the kind is learnt from the Read's response
    assert ecu.read_param("can.master_timeout_ms") == 500
    assert ecu.param_kind("can.master_timeout_ms") == "U32"
    assert ecu.write_param("can.master_timeout_ms", 750) == 750
    # the kind is learnt before the first write too
    assert ecu.write_param("task.init_samples", 3) == 3
    with pytest.raises(ValueError, match="whole number"):
        ecu.write_param("task.init_samples", 2.5)
    assert fake.rejects == []


def test_param_write_rejected_range(pair):
    fake, ecu = pair
    with pytest.raises(ParamError) as ei:
        ecu.write_param("assg.pid.kp", 1000.0)
    err = ei.value
    assert err.result == "Range" and err.param == "assg.pid.kp" and err.value == 2.5
    assert "Range" in str(err) and "value in effect 2.5" in str(err)
    assert fake.param("assg.pid.kp") == 2.5


def test_param_state_and_unknown(pair):
    fake, ecu = pair
    with ecu.keepalive():
        ecu.enable()
        with pytest.raises(ParamError, match="State"):
            ecu.write_param("task.period_us", 2000)
        ecu.disable()
    with pytest.raises(ParamError, match="UnknownId"):
        ecu.read_param(999)
    with pytest.raises(Exception, match="did you mean assg.pid.kp"):
        ecu.read_param("assg.pid.kpp")


def test_param_timeout(chan):
    fake, bus, ecu = open_pair(chan, answer_params=False)
    try:
        t0 = time.monotonic()
        with pytest.raises(EcuTimeout, match="no ParamResponse from node 1 within 0.1 s"):
            ecu.write_param("assg.pid.kp", 1.0, timeout=0.1, kind="Real", retries=1)
        assert time.monotonic() - t0 < 1.0
    finally:
        close_pair(fake, bus, ecu)


def test_status_timeout_without_ecu():
    with can.Bus(interface="virtual", channel=unique_channel()) as bus, Ecu(bus, dbc=str(DBC)) as ecu:
        with pytest.raises(EcuTimeout, match="no Status from node 1"):
            ecu.status(timeout=0.1)


# --------------------------------------------------------------- telemetry
def test_telemetry_and_diagnostics(pair):
    fake, ecu = pair
    s = ecu.telemetry.wait("TelemetryFast", 1.0)
    assert s.signals["Error"] == pytest.approx(0.05)
    assert ecu.telemetry["ControlGains"]["Kp"] == pytest.approx(2.5)
    q = ecu.subscribe(["Pressures"])
    got = q.get(timeout=1.0)
    assert got.name == "Pressures" and got.signals["HeadSide"] == pytest.approx(20.0)
    ecu.unsubscribe(q)
    # a bad frame, then the diagnostics show it
    ecu.bus.send(can.Message(arbitration_id=0x101, data=bytes(4), is_extended_id=False))
    d = ecu.diagnostics(fresh=True, timeout=1.0)
    assert d["RejectedCrc"] == 1 and d["TxFrames"] > 0 and "Page" not in d
    assert ecu.heartbeat() == "PreOperational"


def test_listener_survives_receive_errors(pair):
    fake, ecu = pair
    ecu._listener.on_error(can.CanOperationError("could not unpack received message"))
    assert ecu.rx_errors == 1
    assert ecu.status(fresh=True).mode == "Idle"


@pytest.mark.parametrize("resync_first", [False, True])
def test_refused_requests_do_not_desync(chan, resync_first):
    """A refused request leaves the ECU's counter reference behind; after several in
    a row the next good request must still be accepted (the Ecu re-primes)."""
    fake, bus, ecu = open_pair(chan, resync_first=resync_first)
    try:
        for _ in range(5):
            with pytest.raises(ParamError, match="Range"):
                ecu.write_param("assg.pid.kp", 99.0)
        with pytest.raises(ParamError, match="UnknownId"):
            ecu.read_param(500)
        assert ecu.write_param("assg.pid.kp", 7.0, retries=0) == 7.0
        assert fake.param("assg.pid.kp") == 7.0
    finally:
        close_pair(fake, bus, ecu)


def test_level_checked_against_position_limits(pair):
    fake, ecu = pair
    with pytest.raises(EcuRejected, match=r"level 600 mm outside the stroke 0..500 mm") as ei:
        ecu.set_reference("step", level=600.0)
    assert ei.value.result == "Range"
    assert ecu.position_limits() == (0.0, 500.0)
    ecu.write_param("mon.pos_max_mm", 400.0)          # the cache follows our own write
    with pytest.raises(EcuRejected, match=r"level 450 mm: the ECU would refuse it: a level must stay within "
                                          r"\[0, 400\] mm: the stroke 0..500 mm, mon.pos_min_mm..mon.pos_max_mm"):
        ecu.set_reference("step", level=450.0)
    # the running controller's range counts too, 5 mm inside (issue 25: y_max 480, a step to 490 faulted)
    ecu.write_param("assg.loop.y_max_mm", 360.0)
    assert ecu.position_limits() == (0.0, 355.0)
    with pytest.raises(EcuRejected, match=r"\[0, 355\] mm.*y_min_mm..y_max_mm, 5 mm inside"):
        ecu.set_reference("step", level=358.0)
    ecu.set_reference("step", level=350.0)
    with pytest.raises(EcuRejected, match="set-point -5 mm"):
        ecu.stream_setpoint(-5.0)
    assert fake.wait_for(lambda: fake.reference == 350.0)
    n = len(fake.accepted)
    ecu.set_reference("step", level=600.0, check_limits=False)   # sent: the ECU refuses it
    assert fake.wait_for(lambda: ("Reference", "range") in fake.rejects)
    assert len(fake.accepted) == n


def test_the_client_knows_the_firmware_stroke_and_refuses_a_level_outside_it():
    import re
    from pathlib import Path

    from assg_tools.can import ecu as ecu_mod
    hdr = (Path(__file__).resolve().parents[2] / "firmware" / "app" / "ecu_params.h").read_text()
    stroke = float(re.search(r"#define ECU_STROKE_MM ([0-9.]+)", hdr).group(1))
    assert ecu_mod.STROKE_MM == stroke
    for mm in (-0.5, stroke + 0.5):
        with pytest.raises(EcuRejected, match="stroke"):
            Ecu._check_limits(None, mm, "level", None)  # refused before the ECU's limits are read
