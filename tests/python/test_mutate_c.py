"""scripts/mutate_c.py (make mutation): its mutants are real, compilable edits, and a mutant that a
test catches is reported killed, one the tests do not see survived, one that does not compile
stillborn; the scratch copy gets its source back after each mutant."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "mutate_c.py"
WARN = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wstrict-prototypes", "-Wundef",
        "-Wdouble-promotion", "-Werror"]
OPS = ("ror", "lcr", "aor", "const", "sdl", "neg")
# A source of the project's shape written for this test, not one of the sources under mutation: a
# run of make mutation mutates those, and a test whose mutants moved with them would fail on (and
# so "kill") mutants that no behaviour test sees.
SAMPLE_C = """\
#include <stddef.h>
#include "assg/status.h"

typedef struct { float k, lo, hi, acc; unsigned n; } t_ctl;

int t_step(t_ctl *c, float r, float y, float *u)
{
    float e, v;
    if (c == NULL || u == NULL) {
        return ASSG_ERR_NULL;
    }
    e = r - y;
    c->acc = c->acc + 0.5f * e;
    c->n++;
    if (c->acc > c->hi) {
        c->acc = c->hi;
    } else if (c->acc < c->lo && e <= 0.0f) {
        c->acc = c->lo;
    }
    v = c->k * e + c->acc / 2.0f;
    if (v >= 100.0f || c->n == 3u) {
        v = 100.0f;
    }
    *u = v;
    return (c->n != 0u) ? ASSG_OK : ASSG_ERR_STATE;
}
"""


def _load():
    spec = importlib.util.spec_from_file_location("mutate_c", SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["mutate_c"] = mod
    spec.loader.exec_module(mod)
    return mod


mc = _load()


def _compiles(src: str, tmp: Path, fixed: bool) -> subprocess.CompletedProcess[str]:
    f = tmp / "sample.c"
    f.write_text(src)
    cmd = ["gcc", *WARN, "-O2", "-Ilib/assg/include", "-c", str(f), "-o", str(tmp / "m.o")] + \
        (["-DASSG_FIXED=1"] if fixed else [])
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)


def test_every_mutant_of_each_operator_should_be_a_different_source_that_compiles(tmp_path):
    src = SAMPLE_C
    assert _compiles(src, tmp_path, False).returncode == 0
    muts = mc.generate("lib/assg/src/sample.c", src)
    assert {m.op for m in muts} == set(OPS)
    for m in muts:
        out = m.apply(src)
        assert out != src, m.label()
        assert src[m.start:m.end] == m.orig and out[m.start:m.start + len(m.repl)] == m.repl
        r = _compiles(out, tmp_path, False)
        assert r.returncode == 0, f"{m.label()} does not compile:\n{r.stderr}"


def test_the_operators_should_mutate_what_they_name():
    src = ("int f(int a, int b, float *p)\n{\n    int c = 0;\n    if (a < b && b != 3) {\n        c = a + b * 2;\n"
           "    }\n    *p = 1.5f;\n    f2(c);\n    return c - 1;\n}\n")
    muts = mc.generate("lib/assg/src/x.c", src)
    got = {(m.op, m.orig, m.repl) for m in muts}
    assert ("ror", "<", "<=") in got and ("ror", "!=", "==") in got
    assert ("lcr", "a < b && b != 3", "(a < b || b != 3)") in got
    assert ("aor", "+", "-") in got and ("aor", "*", "/") in got and ("aor", "-", "+") in got
    assert ("const", "3", "4") in got and ("const", "3", "2") in got and ("const", "0", "1") in got
    assert ("const", "1.5f", "1.53f") in got and ("const", "1.5f", "1.47f") in got
    assert ("neg", "(a < b && b != 3)", "(!(a < b && b != 3))") in got
    assert not any(m.op == "sdl" and m.orig.startswith("c = ") for m in muts)  # a plain variable's value
    assert ("sdl", "f2(c);", "{ if (0) { f2(c); } }") in got and ("sdl", "*p = 1.5f;", "{ if (0) { *p = 1.5f; } }") in got
    # not mutated: the declaration "float *p" (not a product), the declaration "int c = 0;" (not deleted)
    assert not any(m.op == "aor" and m.line == 1 for m in muts)
    assert not any(m.op == "sdl" and m.orig.startswith("int c") for m in muts)


def test_comments_strings_and_preprocessor_lines_should_not_be_mutated():
    src = ('#define N (1 + 2)\n#if N > 2 \\\n  && 1\n#endif\nint g(void)\n{\n    /* a < b + 1 */\n'
           '    return puts("x < 1 + 2");\n}\n')
    muts = mc.generate("lib/assg/src/y.c", src)
    assert muts == [], [m.label() for m in muts]


class _FakeScratch:
    def __init__(self, d: Path):
        self.dir = d


# the runner's build targets of a lib/ mutant (one build), then its C suites
MAKEFILE = f"""\
{' '.join(mc.SUITES['lib'][0])}:
\tgcc -std=c99 -Wall -Werror -c lib/assg/src/sq.c -o sq.o
{' '.join(s for s in mc.SUITES['lib'][1] if s != mc.PYTHON_SUITE)}: build-gcc-float
\tgcc -std=c99 -Werror t.c sq.o -o t && ./t
"""
SQ = "int sq(int x)\n{\n    int y = x * x;\n    if (x < 0) {\n        y = y + 0;\n    }\n    return y;\n}\n"
TEST = "#include <stdlib.h>\nint sq(int x);\nint main(void) { return sq(3) == 9 ? EXIT_SUCCESS : EXIT_FAILURE; }\n"


def test_the_runner_should_tell_killed_survived_and_stillborn_and_restore_the_source(tmp_path):
    (tmp_path / "lib/assg/src").mkdir(parents=True)
    (tmp_path / "lib/assg/src/sq.c").write_text(SQ)
    (tmp_path / "t.c").write_text(TEST)
    (tmp_path / "Makefile").write_text(MAKEFILE)
    muts = mc.generate("lib/assg/src/sq.c", SQ)
    sc = _FakeScratch(tmp_path)

    def pick(op, orig, repl):
        return next(m for m in muts if (m.op, m.orig, m.repl) == (op, orig, repl))

    log = tmp_path / "log"
    assert mc.test_mutant(pick("aor", "*", "/"), sc, 60, log, full=False) == "killed"  # 3 / 3 = 1
    # x < 0 never holds in the test, and y + 0 is y: nothing observable changes
    assert mc.test_mutant(pick("ror", "<", "<="), sc, 60, log, full=False) == "survived"
    still = mc.Mutant("lib/assg/src/sq.c", SQ.index("int y"), SQ.index("int y") + 3, "int int", "sdl", 3, "int")
    assert mc.test_mutant(still, sc, 60, log, full=False) == "stillborn"
    assert (tmp_path / "lib/assg/src/sq.c").read_text() == SQ


LIB = ROOT / "build" / "gcc-float" / "libassg.a"


@pytest.mark.needs_build(LIB, "build-gcc-float")
def test_a_known_bug_in_the_pid_should_be_killed_by_its_unit_test(tmp_path):
    """The PID's check of a negative kp at init, branches swapped: every valid config is refused,
    and tests/unit/test_pid.c fails (its pid.c, mutated, linked ahead of the float library)."""
    path = "lib/assg/src/pid.c"
    # the version in git's index, not the file: make mutation mutates the file (in its scratch copy,
    # whose index holds the unmutated sources), and this test must not move with it
    src = subprocess.run(["git", "show", f":{path}"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    m = next(m for m in mc.generate(path, src) if m.op == "neg" and m.orig.startswith("(cfg->kp < ASSG_R(0.0)"))

    def build_and_run(pid_src: str, tag: str) -> int:
        f = tmp_path / f"pid_{tag}.c"
        f.write_text(pid_src)
        exe = tmp_path / f"test_pid_{tag}"
        r = subprocess.run(["gcc", *WARN, "-O1", "-Ilib/assg/include", "-Ilib/assg/src", "-Itests/support",
                            "tests/unit/test_pid.c", *map(str, sorted((ROOT / "tests/support").glob("*.c"))),
                            str(f), str(LIB), "-lcmocka", "-lm", "-o", str(exe)], cwd=ROOT, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        return subprocess.run([str(exe)], capture_output=True, text=True).returncode

    assert build_and_run(src, "orig") == 0
    assert build_and_run(m.apply(src), "mutant") != 0


def test_the_interval_of_a_score_should_be_the_wilson_interval():
    # 9 of 10 and 45 of 50, 95 %: the Wilson score interval, from its formula in double precision,
    # (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), z = 1.959964 (the 97.5 % normal quantile)
    z = 1.959964
    for k, n in ((9, 10), (45, 50), (0, 7), (7, 7)):
        p = k / n
        c, h = p + z * z / (2 * n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
        lo, hi = mc.wilson(k, n)
        assert lo == pytest.approx(max(0.0, (c - h) / (1 + z * z / n)), abs=1e-5)
        assert hi == pytest.approx(min(1.0, (c + h) / (1 + z * z / n)), abs=1e-5)
    assert mc.wilson(9, 10) == pytest.approx((0.5958, 0.9821), abs=1e-4)  # the textbook figures
    # what the brief asks for: a +-5 % interval near a 90 % score needs about 150 mutants per directory
    lo, hi = mc.wilson(135, 150)
    assert hi - lo < 0.10 < mc.wilson(27, 30)[1] - mc.wilson(27, 30)[0]


def test_a_sample_should_draw_that_many_mutants_from_each_directory(capsys):
    assert mc.main(["mutate_c.py", "--list", "--sample", "5", "--seed", "3", "host_sim/src", "firmware/app"]) == 0
    labels = capsys.readouterr().out.split("\n")
    labels = [ln for ln in labels if ln]
    assert sum(ln.startswith("host_sim/src/") for ln in labels) == 5
    assert sum(ln.startswith("firmware/app/") for ln in labels) == 5
    assert mc.main(["mutate_c.py", "--list", "--sample", "5", "--seed", "3", "host_sim/src", "firmware/app"]) == 0
    assert [ln for ln in capsys.readouterr().out.split("\n") if ln] == labels  # the seed gives the same draw
