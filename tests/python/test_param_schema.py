"""The controller parameter schema (params/schema.toml) is what every part uses.

Each test checks one product of the schema by its behaviour, not by its source text:
- the SIL's INI reader (build/host/assg_sil) takes every parameter of each of its users at
  the ends of its range, refuses it just outside with the reader's message, refuses it for
  the controllers that do not use it, and requires it in their files;
- the firmware (build/linux/assg_ecu-float --list, and the DBC's ParamId table the tools
  use) has every firmware parameter of each controller, in the schema's order, as one block
  of ids, with the schema's type and range, and no controller parameter the schema lacks;
- the tuner's search space (tune.SPACES) is the schema's tuned list with its start values,
  scales and intervals, and leaves the fixed and derived parameters alone;
- the committed params/ctl_<controller>.ini give exactly the schema's keys, inside the ranges;
- firmware/tools/gen_schema.py refuses a broken schema with a message naming the parameter.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import cantools
import numpy as np
import pytest

from assg_tools import ini_text, schema, silrun, tune

ROOT = Path(__file__).resolve().parents[2]
SIL = ROOT / "build" / "host" / "assg_sil"
ECU = ROOT / "build" / "linux" / "assg_ecu-float"
DBC = ROOT / "firmware" / "can" / "assg.dbc"
S = schema.load(ROOT)


def run_set(ctl: str, assignment: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(SIL), "--scenario", "scenarios/trapezoid.ini", "--controller", ctl, "--set", assignment],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)


def outside(lo: float, hi: float) -> tuple[float, float]:
    """A value just below lo and one just above hi (1 % of the end, at least 1e-3)."""
    return lo - max(1e-3, abs(lo) * 0.01), hi + max(1e-3, abs(hi) * 0.01)


def test_the_controllers_are_the_runners():
    assert tuple(S.controllers) == silrun.CONTROLLERS


@pytest.mark.needs_build(SIL, "sil-bin")
def test_the_sil_reader_takes_each_parameter_inside_its_range_and_refuses_it_outside():
    for key, p in S.params.items():
        sec, k = key.split(".")
        for ctl in p.users:
            for v in (p.lo, p.hi):
                r = run_set(ctl, f"{key}={v!r}")
                # a cross-field rule may still refuse the set (y_min = y_max ...): never the range
                assert f"[{sec}] {k}: " not in r.stderr or "outside" not in r.stderr, (ctl, key, v, r.stderr)
                assert "not a parameter" not in r.stderr and "unknown" not in r.stderr, (ctl, key, v, r.stderr)
            for v in outside(p.lo, p.hi):
                r = run_set(ctl, f"{key}={v!r}")
                want = f"assg_sil: --set {key}={v!r}: [{sec}] {k}: {v:g} is outside [{p.lo:g}, {p.hi:g}]"
                assert r.returncode != 0 and r.stderr.strip() == want, (ctl, key, v, r.stderr)
        for ctl in set(S.controllers) - set(p.users):
            r = run_set(ctl, f"{key}={p.lo!r}")
            assert r.stderr.strip().endswith(f"[{sec}] {k}: not a parameter of controller {ctl}"), (ctl, key)


@pytest.mark.needs_build(SIL, "sil-bin")
def test_the_sil_reader_requires_every_parameter_of_the_controller(tmp_path):
    for ctl in S.controllers:
        lines = (ROOT / "params" / f"ctl_{ctl}.ini").read_text().splitlines()
        for p in S.of(ctl):
            sec, k = p.name.split(".")
            # drop the key's line from its section
            out, cur = [], None
            for ln in lines:
                m = re.fullmatch(r"\[(\w+)\]", ln.strip())
                cur = m.group(1) if m else cur
                if not (cur == sec and re.match(rf"{k}\s*=", ln.strip())):
                    out.append(ln)
            assert len(out) == len(lines) - 1, (ctl, p.name)
            f = tmp_path / f"{ctl}.ini"
            f.write_text("\n".join(out) + "\n")
            r = subprocess.run([str(SIL), "--scenario", "scenarios/trapezoid.ini", "--controller", ctl,
                                "--params", str(f)], cwd=ROOT, capture_output=True, text=True, timeout=60)
            assert r.returncode != 0 and f"[{sec}] {k}: missing (required by controller {ctl})" in r.stderr, \
                (ctl, p.name, r.stderr)


def _listing() -> list[tuple[str, str, float, float]]:
    out = subprocess.run([str(ECU), "--list"], capture_output=True, text=True, timeout=30, check=True).stdout
    rows = []
    for ln in out.splitlines():
        m = re.fullmatch(r"(\S+)\s+(real|coef|u32)\s+\[(\S+), (\S+)\], default \S+", ln.strip())
        assert m, ln
        rows.append((m.group(1), m.group(2), float(m.group(3)), float(m.group(4))))
    return rows


@pytest.mark.needs_build(ECU, "fw-linux")
def test_the_firmware_table_has_each_firmware_parameter_with_its_range_and_the_dbc_its_id():
    rows = _listing()
    names = [r[0] for r in rows]
    choices = cantools.database.load_file(str(DBC)).get_message_by_name("ParamRequest") \
        .get_signal_by_name("ParamId").choices
    dbc_id = {str(v): k for k, v in choices.items()}
    for ctl in S.controllers:
        fw1 = [p for p in S.of(ctl) if p.firmware and p.fw_block == 1]
        fw2 = [p for p in S.of(ctl) if p.firmware and p.fw_block == 2]
        fw = fw1 + fw2
        want = [f"{ctl}.{p.name}" for p in fw]
        # a block of ids in the schema's order; the fw_block 2 parameters another block, after the
        # ids of the first release (the CAN page's)
        for blk in (fw1, fw2):
            if blk:
                first = names.index(f"{ctl}.{blk[0].name}")
                assert names[first:first + len(blk)] == [f"{ctl}.{p.name}" for p in blk], ctl
        if fw2:
            assert names.index(f"{ctl}.{fw2[0].name}") > names.index("can.diag_ms"), ctl
        assert [n for n in names if n.startswith(f"{ctl}.")] == want, ctl  # and nothing else of the controller
        for p in fw:
            first = names.index(f"{ctl}.{p.name}")
            name, typ, lo, hi = rows[first]
            assert typ == p.type, name
            # the float build holds the range in single precision (and lists 9 digits of it)
            assert (np.float32(lo), np.float32(hi)) == (np.float32(p.lo), np.float32(p.hi)), name
            assert dbc_id[name] == first, name                       # the id the tools send
        for p in S.of(ctl):
            if not p.firmware:
                assert f"{ctl}.{p.name}" not in names


def test_the_tuner_searches_the_schemas_tuned_parameters_with_its_treatment():
    for ctl, c in S.controllers.items():
        space = tune.SPACES[ctl]
        assert [d.key for d in space] == c["tuned"], ctl
        for d in space:
            p = S.params.get(d.key)
            spec = S.coordinates[d.key] if p is None else p.__dict__
            assert d.x0 == spec["start"], (ctl, d.key)
            assert d.log == (spec["tune"] == "log"), (ctl, d.key)
            assert d.off == bool(spec.get("off", False)), (ctl, d.key)
            if spec.get("why"):
                assert d.why == spec["why"], (ctl, d.key)
            if isinstance(spec.get("search"), list):
                assert (d.lo, d.hi) == tuple(spec["search"]), (ctl, d.key)
            if p is not None:
                assert p.lo <= d.lo < d.hi <= p.hi, (ctl, d.key)
        searched = {d.key for d in space}
        for p in S.of(ctl):
            assert (p.name in searched) == (p.tune in ("log", "linear")), (ctl, p.name)


def test_the_committed_parameter_files_give_exactly_the_schemas_keys_inside_the_ranges():
    for ctl in S.controllers:
        flat = {f"{s}.{k}": v for s, kv in ini_text.read_ini(ROOT / "params" / f"ctl_{ctl}.ini").items()
                for k, v in kv.items()}
        assert sorted(flat) == sorted(p.name for p in S.of(ctl)), ctl
        for p in S.of(ctl):
            x = float(flat[p.name])
            assert p.lo <= x <= p.hi, (ctl, p.name, x)
            if p.type == "u32":
                assert x == int(x), (ctl, p.name, x)


def _gen(tmp_path: Path, text: str) -> subprocess.CompletedProcess:
    f = tmp_path / "schema.toml"
    f.write_text(text)
    return subprocess.run([sys.executable, str(ROOT / "firmware" / "tools" / "gen_schema.py"), str(tmp_path / "o.h"),
                           str(f)], capture_output=True, text=True, timeout=60)


def test_the_generator_refuses_a_broken_schema_naming_the_parameter(tmp_path):
    good = (ROOT / schema.SCHEMA).read_text()
    assert _gen(tmp_path, good).returncode == 0
    kp = '[param."pid.kp"]\nid = "KP"\n'
    assert kp in good
    cases = [
        (good.replace('range = [0.0, 10000.0]\nusers = ["pid", "fpid", "smcpid", "assg", "pid_ff", "assg_ff", '
                      '"smithpid"]\ncfg = "kp"',
                      'range = [10.0, 1.0]\nusers = ["pid", "fpid", "smcpid", "assg", "pid_ff", "assg_ff", '
                      '"smithpid"]\ncfg = "kp"'),
         '[param."pid.kp"]: range must be [lo, hi] with lo < hi'),
        (good.replace(kp, kp + 'colour = "red"\n'), "[param.\"pid.kp\"]: unknown field(s) ['colour']"),
        (good.replace(kp, '[param."pid.kp"]\nid = "KI"\n'), "[param.\"pid.ki\"]: id 'KI' is repeated"),
        (good.replace('"pid.kp", "pid.ki", "pid.kd", "loop.d_tau_s", "loop.d_ref_weight"]\n\n[controller.fpid]',
                      '"pid.ki", "pid.kd", "loop.d_tau_s", "loop.d_ref_weight"]\n\n[controller.fpid]'),
         "[controller.pid] tuned must list each of its searched parameters once (and coordinates): "
         "not searched [], missing ['pid.kp']"),
        (good + '\n[param."gain.k9"]\nid = "K9"\nunit = "1"\nrange = [0.0, 1.0]\nusers = ["pidff"]\ncfg = "k9"\n'
                'tune = "fixed"\n', '[param."gain.k9"]: users must name controllers of the schema'),
        (good + '\n[param."gain.k9"]\nid = "K9"\nunit = "1"\nrange = [0.0, 1.0]\nusers = ["pid"]\ncfg = "k9"\n'
                'tune = "fixed"\n', '[param."gain.k9"]: controller pid has no cfg_prefix/fw_prefix for section [gain]'),
    ]
    for text, needle in cases:
        r = _gen(tmp_path, text)
        assert r.returncode != 0 and needle in r.stderr, (needle, r.stderr)
