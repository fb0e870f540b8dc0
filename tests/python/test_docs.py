"""The guide keeps its claims: the figures come from the generated files, the examples are run.

* Figures: a figure of a generated file (results/bench_target.md, results/bench.md) appears in a page only
  inside a marker that scripts/doc_figures.py fills in from the file, and every marker equals its source
  (issue 28: the app tick was copied as 4 245.5 into four pages while the file said 4 251.4).
* Examples: a code block after `<!-- docs-test: vecu -->` is run as a shell session (bash, from the
  repository root, the venv's scripts on PATH, a virtual ECU on a group of its own as CAN_INTERFACE /
  CAN_CHANNEL, in a temporary folder for the files it writes). Lines that start with `$ ` are commands;
  the lines after one are its output (stdout and stderr, unbuffered). In an expected line `...` matches
  any text, and with `tol=X` in the marker each number must be within the relative tolerance X of the
  one printed (the words between them must be equal). A block after `<!-- docs-test: python -->` is run
  as a script with the vECU's group in place of the guide's 239.74.163.2 (issue 28: tools.md showed
  outputs of an older version, "value in effect 2.5", "10000 samples over 10.00 s").
* Claims the issue found untrue: `make help` lists every `make TARGET` the guide names, `assg_ecu --list`
  prints the name, type, range and default of each parameter (docs/firmware.md).
"""
from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "linux" / "assg_ecu"
BIN = Path(sys.executable).parent
PAGES = [ROOT / "README.md"] + sorted(p for p in (ROOT / "docs").glob("*.md") if p.name != "can.md")
MARK = re.compile(r"<!-- docs-test: (\w+)((?: \w+=\S+)*) -->\n\n?((?:```\w*\n[\s\S]*?\n```)|(?:(?: {4}.*\n|\n)+))")
NUM = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
DOC_GROUP = "239.74.163.2"


def blocks(kind: str) -> list[tuple[str, int, dict, str]]:
    """(page, line, options, code) of every block marked `docs-test: kind`."""
    out = []
    for p in PAGES:
        text = p.read_text()
        for m in MARK.finditer(text):
            if m[1] != kind:
                continue
            opts = dict(kv.split("=", 1) for kv in m[2].split())
            body = m[3]
            if body.startswith("```"):
                code = body.split("\n", 1)[1].rsplit("```", 1)[0]
            else:
                code = "\n".join(ln[4:] for ln in body.splitlines()).strip("\n") + "\n"
            out.append((p.name, text[:m.start()].count("\n") + 1, opts, code))
    return out


def _line_matches(want: str, got: str, tol: float) -> bool:
    pattern, nums = "", []
    for piece in re.split(r"(\.\.\.)", want):
        if piece == "...":
            pattern += ".*?"
            continue
        pos = 0
        for m in NUM.finditer(piece) if tol > 0 else ():
            pattern += re.escape(piece[pos:m.start()]) + r"([-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?)"
            nums.append(float(m[0]))
            pos = m.end()
        pattern += re.escape(piece[pos:])
    m = re.fullmatch(pattern, got)
    if m is None:
        return False
    return all(math.isclose(float(g), w, rel_tol=tol, abs_tol=1e-12) for g, w in zip(m.groups(), nums))


def session(code: str) -> list[tuple[str, list[str]]]:
    """[(command, expected output lines)] of a shell block."""
    out: list[tuple[str, list[str]]] = []
    for ln in code.splitlines():
        if ln.startswith("$ "):
            out.append((ln[2:], []))
        elif out:
            out[-1][1].append(ln)
    return out


@pytest.fixture
def vecu(mcast_addr, tmp_path):
    group = mcast_addr[0]  # python-can's default port, as the guide's commands use it
    p = subprocess.Popen([str(ECU), "--can", f"udp_multicast:{group}"], cwd=ROOT, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    env = dict(os.environ, PATH=f"{BIN}:{os.environ['PATH']}", CAN_INTERFACE="udp_multicast", CAN_CHANNEL=group,
               PYTHONUNBUFFERED="1", PYTHONPATH=str(ROOT / "tools"))
    env.pop("ASSG_NODE", None)
    ready = subprocess.run([str(BIN / "assg-ctl"), "-t", "10", "status"], env=env, capture_output=True, text=True,
                           timeout=60)
    assert ready.returncode == 0, ready.stderr  # the vECU answers: readiness, no sleep
    try:
        yield group, env, tmp_path
    finally:
        p.send_signal(signal.SIGTERM)
        p.communicate(timeout=10)


def _run_session(page: str, line: int, opts: dict, code: str, env: dict, cwd: Path) -> None:
    tol = float(opts.get("tol", "0"))
    for cmd, want in session(code):
        cmd = cmd.replace("docs/", f"{ROOT}/docs/").replace(" lib/", f" {ROOT}/lib/")
        r = subprocess.run(["bash", "-c", f"{{ {cmd}\n}} 2>&1"], cwd=cwd, env=env, capture_output=True, text=True,
                           timeout=120)
        got = r.stdout.rstrip("\n").split("\n") if r.stdout.strip() else []
        where = f"{page}:{line}: $ {cmd}"
        assert len(got) == len(want), f"{where}\nexpected:\n" + "\n".join(want) + "\ngot:\n" + "\n".join(got)
        for w, g in zip(want, got):
            assert _line_matches(w, g, tol), f"{where}\nexpected: {w}\ngot:      {g}"


def _ids(bs):
    return [f"{b[0]}:{b[1]}" for b in bs]


VECU_BLOCKS = blocks("vecu")
SLOW_BLOCKS = blocks("vecu_slow")
PY_BLOCKS = blocks("python")


@pytest.mark.needs_build(ECU, "fw-linux")
@pytest.mark.parametrize("page,line,opts,code", VECU_BLOCKS, ids=_ids(VECU_BLOCKS))
def test_the_guides_shell_examples_print_what_it_shows(vecu, page, line, opts, code):
    _group, env, cwd = vecu
    _run_session(page, line, opts, code, env, cwd)


@pytest.mark.slow  # a run of 10 s in real time
@pytest.mark.needs_build(ECU, "fw-linux")
@pytest.mark.parametrize("page,line,opts,code", SLOW_BLOCKS, ids=_ids(SLOW_BLOCKS))
def test_the_guides_long_shell_examples_print_what_it_shows(vecu, page, line, opts, code):
    _group, env, cwd = vecu
    _run_session(page, line, opts, code, env, cwd)


@pytest.mark.slow  # the API example runs 10 s
@pytest.mark.needs_build(ECU, "fw-linux")
@pytest.mark.parametrize("page,line,opts,code", PY_BLOCKS, ids=_ids(PY_BLOCKS))
def test_the_guides_python_examples_run(vecu, page, line, opts, code):
    group, env, cwd = vecu
    script = cwd / "example.py"
    script.write_text(code.replace(DOC_GROUP, group))
    r = subprocess.run([sys.executable, str(script)], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"{page}:{line}: {r.stderr[-2000:]}"


def test_there_are_examples_to_run():
    assert VECU_BLOCKS and SLOW_BLOCKS and PY_BLOCKS, (VECU_BLOCKS, SLOW_BLOCKS, PY_BLOCKS)


def test_the_guides_figures_come_from_the_generated_files():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "doc_figures.py")], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr


def test_the_figure_check_fails_on_a_copied_figure(tmp_path):
    """The check is not vacuous: a page with the app tick copied unmarked, or a stale marked one, fails it."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import doc_figures
    page = tmp_path / "page.md"
    tick = doc_figures.figure("results/bench_target.md", "app tick (ASSG)", 1)
    page.write_text(f"the whole tick costs {tick}, and\n"
                    f'<!-- fig results/bench_target.md "app tick (ASSG)" 1 -->4245.5<!-- /fig --> marked, and\n'
                    "4 245.5 instructions per tick typed in\n")
    bad = doc_figures.problems([page])
    assert len(bad) == 3, bad
    for what in ("copied unmarked", "differs from its source", "is typed in"):
        assert any(what in b for b in bad), (what, bad)


def test_the_figure_check_leaves_a_dotted_number_alone(tmp_path):
    """A guarded figure inside a dotted number (an IPv4 group such as 239.74.163.2 when a figure is 163.2) is
    not a copied figure; the same figure standing alone at the end of a sentence still is."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import doc_figures
    fig = sorted(doc_figures.guarded_figures())[0]
    page = tmp_path / "page.md"
    page.write_text(f"assg-ctl -c 239.74.{fig} status, 10.{fig}.7 and 1.{fig}\n")
    assert doc_figures.problems([page]) == []
    page.write_text(f"it costs {fig}.\n")
    assert len(doc_figures.problems([page])) == 1


def test_make_help_lists_every_target_the_guide_names():
    names = set()
    for p in PAGES:
        names |= set(re.findall(r"`make ([a-z][a-z0-9_-]+)", p.read_text()))
    out = subprocess.run(["make", "-s", "help"], cwd=ROOT, capture_output=True, text=True, timeout=60).stdout
    listed = set(re.findall(r"^\s+make (\S+)", out, re.M))
    assert names - listed == set(), f"make help does not list: {sorted(names - listed)}"


@pytest.mark.needs_build(ECU, "fw-linux")
def test_assg_ecu_list_prints_name_type_range_and_default():
    """docs/firmware.md: every parameter has a descriptor (name, type, range, default); --list prints them."""
    out = subprocess.run([str(ECU), "--list"], capture_output=True, text=True, timeout=30, check=True).stdout
    lines = out.splitlines()
    assert len(lines) > 100
    for ln in lines:
        m = re.fullmatch(r"(\S+)\s+(real|coef|u32)\s+\[(\S+), (\S+)\], default (\S+)", ln)
        assert m, ln
        lo, hi, d = (float(x) for x in m.groups()[2:])
        assert lo <= d <= hi, ln
