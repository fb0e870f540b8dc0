"""nodecheck.TickWatch: two ECUs answering as one node, told from their Status Ticks, and restarts not.

The sequences are what the vECU sends (Status every 100 ticks from its start): interleaved pairs of
two ECUs in every order, and one ECU restarting, also twice within a second, which the first version
of the rule ("Tick went back twice in 10 frames") took for two ECUs in test_vecu_nv.py's kill-and-restart
session."""
from __future__ import annotations

import random

from assg_tools.can.nodecheck import TickWatch


def first_alarm(seq: list[int]) -> int | None:
    w = TickWatch()
    for i, t in enumerate(seq):
        if w.add(1, t) is not None:
            return i
    return None


def test_one_ecu_and_its_restarts_are_not_two():
    assert first_alarm(list(range(100, 20000, 100))) is None
    assert first_alarm([10000, 10100, 10200, 100, 200, 100, 200, 300, 100, 200, 300, 400]) is None
    assert first_alarm([300, 100, 200, 300, 400, 500, 100, 200, 300, 400]) is None
    assert first_alarm([1000, 1100, 1300, 1600]) is None        # lost Status frames: gaps, still one ECU


def test_two_interleaved_ecus_are_told_within_a_few_frames():
    assert first_alarm([1000, 500, 1100, 600, 1200, 700]) == 4     # the second behind
    assert first_alarm([1000, 1000, 1100, 1100, 1200, 1200]) == 4  # started together
    assert first_alarm([1000, 1100, 1100, 1200, 1200, 1300]) == 5  # the second ahead by one period
    rng = random.Random(1)
    for _ in range(200):                                           # the two Status in either order each period
        seq = []
        for k in range(30):
            pair = [10000 + 100 * k, 500 + 100 * k]
            rng.shuffle(pair)
            seq += pair
        alarm = first_alarm(seq)
        assert alarm is not None and alarm < 12, seq[:12]


def test_the_message_names_the_node_and_is_kept():
    w = TickWatch()
    for t in (1000, 500, 1100, 600, 1200):
        msg = w.add(7, t)
    assert msg is not None and msg.startswith("two ECUs answer as node 7") and "\n" not in msg
    assert w.add(7, 1300) == msg and w.conflicts == {7: msg}
    assert w.add(3, 100) is None                                     # other nodes are apart
