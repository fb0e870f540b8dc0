"""The runner's replay mode (host_sim/sil/sil_replay.h): the C plant alone, driven by a logged motor command.

The reference is the runner's own closed loop: a SIL run's plant saw exactly the command of its CSV
(u_applied_rpm, written with 9 significant digits), so replaying that command on the same plant must give the
run's piston position and pressures again (up to the CSV's rounding).  The batch mode must give, block by block,
what single runs give; bad logs and bad parameter sets get an error naming the line, the column or the key."""

from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
HIDDEN = Path(__file__).resolve().parent / "ident_hidden.ini"
PLANT = ROOT / "params" / "eha_default.ini"

pytestmark = pytest.mark.needs_build(SIL, "sil-bin")

#: the [plant] overrides of ident_hidden.ini as --set options of the replay
HIDDEN_SETS = ["plant.fluid.bulk_modulus_pa=8e8", "plant.mechanics.mass_kg=25",
               "plant.mechanics.viscous_friction_n_per_m_per_s=1400", "plant.motor.time_constant_s=0.015",
               "plant.mechanics.coulomb_friction_n=100", "plant.mechanics.stribeck_friction_n=100"]


def run(args, **kw):
    return subprocess.run([str(SIL), *args], cwd=ROOT, capture_output=True, text=True, timeout=120, **kw)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def closed_loop(tmp_path_factory):
    """A 4 s closed-loop run of the hidden plant and its command as a replay log."""
    d = tmp_path_factory.mktemp("replay")
    scen = d / "short.ini"
    scen.write_text(HIDDEN.read_text().replace("duration_s = 20", "duration_s = 4"))
    out = d / "run.csv"
    r = run(["--scenario", str(scen), "--controller", "pid", "--csv", str(out)])
    assert r.returncode == 0, r.stderr
    sil = read_csv(out)
    log = d / "log.csv"
    np.savetxt(log, np.column_stack([sil["t_s"], sil["u_applied_rpm"], sil["load_n"], sil["pos_m"]]),
               delimiter=",", header="t_s,u_rpm,load_n,pos_m", comments="", fmt="%.9g")
    return sil, log, d


def test_replay_should_reproduce_the_closed_loop_plant(closed_loop):
    sil, log, d = closed_loop
    out = d / "replayed.csv"
    r = run(["--replay", str(log), "--plant", str(PLANT), *sum((["--set", s] for s in HIDDEN_SETS), []),
             "--out", str(out)])
    assert r.returncode == 0, r.stderr
    rep = read_csv(out)
    assert list(rep) == ["t_s", "pos_m", "vel_m_s", "p_h_bar", "p_r_bar", "omega_rpm"]
    assert np.array_equal(rep["t_s"], sil["t_s"])
    assert np.ptp(sil["pos_m"]) > 5e-3  # the run moves
    # the command's 9 digits: 1e-9 relative, integrated over 4 s of motion
    assert np.max(np.abs(rep["pos_m"] - sil["pos_m"])) < 1e-7
    for c in ("p_h_bar", "p_r_bar"):  # the run's CSV has 6 digits of the pressures
        assert np.max(np.abs(rep[c] - sil[c]) / sil[c]) < 2e-5
    # without the load column the plant is another one: the load is an input
    nl = d / "noload.csv"
    nl.write_text("\n".join(",".join(c for i, c in enumerate(line.split(",")) if i != 2)
                             for line in log.read_text().splitlines()) + "\n")
    r = run(["--replay", str(nl), "--plant", str(PLANT), *sum((["--set", s] for s in HIDDEN_SETS), []),
             "--outputs", "pos_m"])
    assert r.returncode == 0, r.stderr
    pos = np.array([float(line.split(",")[1]) for line in r.stdout.splitlines()[1:]])
    assert np.max(np.abs(pos - sil["pos_m"])) > 1e-3
    # and the default plant is another plant: the replay is not a copy of the log
    r = run(["--replay", str(log), "--plant", str(PLANT), "--outputs", "pos_m"])
    assert r.returncode == 0, r.stderr
    pos = np.array([float(line.split(",")[1]) for line in r.stdout.splitlines()[1:]])
    assert np.max(np.abs(pos - sil["pos_m"])) > 1e-3


def test_batch_should_give_one_block_per_parameter_line(closed_loop):
    sil, log, d = closed_loop
    lines = [" ".join(HIDDEN_SETS), "", "plant.fluid.bulk_modulus_pa=-5", " ".join(HIDDEN_SETS[:2]),
             "plant.nosuch.key=1"]
    r = run(["--replay", str(log), "--plant", str(PLANT), "--outputs", "pos_m,p_h_bar", "--batch"],
            input="\n".join(lines) + "\n")
    assert r.returncode == 0, r.stderr
    out = r.stdout.splitlines()
    blocks, i = [], 0
    while i < len(out):
        head = out[i].split(" ", 1)
        if head[0] == "ok":
            n = int(head[1])
            blocks.append(np.array([[float(v) for v in row.split()] for row in out[i + 1:i + 1 + n]]))
            i += 1 + n
        else:
            assert head[0] == "error"
            blocks.append(head[1])
            i += 1
    assert len(blocks) == 5
    assert "bulk_modulus_pa" in blocks[2] and "plant.fluid.bulk_modulus_pa=-5" in blocks[2]
    assert "nosuch" in blocks[4]
    # each ok block equals the single run of its set
    for blk, sets in ((blocks[0], HIDDEN_SETS), (blocks[1], []), (blocks[3], HIDDEN_SETS[:2])):
        single = run(["--replay", str(log), "--plant", str(PLANT), *sum((["--set", s] for s in sets), []),
                      "--outputs", "pos_m,p_h_bar"])
        assert single.returncode == 0, single.stderr
        ref = np.array([[float(v) for v in row.split(",")[1:]] for row in single.stdout.splitlines()[1:]])
        assert blk.shape == ref.shape == (sil["t_s"].size, 2)
        assert np.array_equal(blk, ref)
    assert np.max(np.abs(blocks[0][:, 0] - sil["pos_m"])) < 1e-7
    assert not np.array_equal(blocks[0], blocks[1])


@pytest.mark.parametrize("text, expect", [
    ("t_s,pos_m\n0,0.25\n0.001,0.25\n", "no u_rpm column"),
    ("u_rpm,pos_m\n0,0.25\n", "no t_s column"),
    ("t_s,u_rpm,pos_m\n0,0,0.25\n0.001,,0.25\n", ":3: column u_rpm"),
    ("t_s,u_rpm,pos_m\n0,0,0.25\n0.001,x,0.25\n", ":3: column u_rpm"),
    ("t_s,u_rpm,pos_m\n0,0,0.25\n0.002,1,0.25\n0.001,1,0.25\n", ":4: t_s 0.001"),
    ("t_s,u_rpm,pos_m\n0,0,0.25\n2,1,0.25\n", "at most 1 s"),
    ("t_s,u_rpm\n0,0\n0.001,1\n", "give --y0"),
    ("t_s,u_rpm,pos_m\n", "no rows"),
    ("t_s,u_rpm,pos_m\n0,0,0.7\n0.001,1,0.7\n", "outside the stroke"),
])
def test_replay_should_refuse_a_bad_log(tmp_path, text, expect):
    log = tmp_path / "bad.csv"
    log.write_text(text)
    r = run(["--replay", str(log), "--plant", str(PLANT)])
    assert r.returncode == 1
    assert expect in r.stderr
    assert str(log) in r.stderr


@pytest.mark.parametrize("args, status, expect", [
    (["--set", "fluid.bulk_modulus_pa=8e8"], 1, "expected plant.section.key=value"),
    (["--set", "plant.fluid.bulk_modulus_pa=abc"], 1, "bulk_modulus_pa"),
    (["--set", "plant.mechanics.coulomb_friction_n=50"], 1, "stribeck"),
    (["--outputs", "pos_m,force"], 2, "--outputs"),
    (["--batch", "--out", "x.csv"], 2, "no --out"),
    (["--y0", "mid"], 2, "--y0"),
])
def test_replay_should_refuse_bad_options(tmp_path, args, status, expect):
    log = tmp_path / "ok.csv"
    log.write_text("t_s,u_rpm,pos_m\n0,0,0.25\n0.001,1,0.25\n")
    r = run(["--replay", str(log), "--plant", str(PLANT), *args])
    assert r.returncode == status, r.stderr
    assert expect in r.stderr
