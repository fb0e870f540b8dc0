#!/usr/bin/env python3
"""Mutation testing of the C sources: does `make check` notice a small, plausible bug?

A mutant is one small edit of one C source file, made by one of these operators:

  ror     relational operator swapped: < <=, <= <, > >=, >= >, == !=, != ==
  lcr     logical connector swapped: && ||, || &&
  aor     binary arithmetic operator swapped: + -, - +, * /, / *
  const   numeric literal: an integer +1 and -1; a non-zero real x(1 + 2 %) and x(1 - 2 %)
  sdl     statement deleted: an expression statement (a store through s->x, *p or a[i], a call,
          ++/--, x op= y) S; becomes { if (0) { S; } } (it never runs, and what it names stays
          used, so that it compiles); "x = ...;" to a plain variable is left alone
  neg     branches swapped: if (c) becomes if (!(c)) (the then- and the else-branch trade places)

Every mutant is applied alone, in a scratch copy of the tree (the working tree is never
written: an interrupted run, Ctrl-C included, leaves it as it was; the scratch copy is removed).
The kill criterion is `make check`: a mutant is killed when a suite of `make check` fails on it.
To save time the runner builds each mutant once (what those suites need; a mutant that does not
compile is "stillborn": the compiler, not a test, rejects it, and it is left out of the score),
then runs only the suites of `make check` that compile the mutated directory, the C suites first
and the Python tests last, each only when the ones before it passed (SUITES below).
A mutant whose run exceeds --timeout is counted as killed (timeout) and listed as such.

  scripts/mutate_c.py --list lib/assg/src/pid.c         the mutants of a file, nothing run
  scripts/mutate_c.py --sample 40 --seed 1 lib          a sample of 40 mutants of each directory, run
  scripts/mutate_c.py --sample 40 --seed 1 -j1 --out results/mutation.md lib/assg/src/pid.c

The score of a directory is killed / (killed + survived), where the survivors that
tests/mutation/equivalent.txt lists as equivalent (they change no behaviour) are left out
and listed with the reason. Standard library only.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_DIRS = ("lib/assg/src", "host_sim/src", "firmware/app")
EQUIVALENT_FILE = ROOT / "tests" / "mutation" / "equivalent.txt"

# The build of a mutant: what the suites of `make check` that compile the mutated directory need
# (built once; a mutant that does not compile is stillborn), then those suites, cheapest first,
# each one only when the ones before it passed. A suite that does not compile the directory is
# not run: it cannot see the mutant (test-gcc-* do not compile firmware/app). check-python runs the
# SIL runner, the plant tools, the virtual ECU and can_echo, which compile all three directories.
CHECK_BUILD = ["build-gcc-float", "build-gcc-fixed", "fw-linux", "eha-tools", "sil-bin", "can-echo",
               "model-trace", "check-firmware-build"]
SUITES = {
    "lib": (CHECK_BUILD, ["test-gcc-float", "test-gcc-fixed", "check-firmware", "check-python"]),
    "host_sim": (CHECK_BUILD, ["test-gcc-float", "test-gcc-fixed", "check-firmware", "check-python"]),
    "firmware": (["fw-linux", "can-echo", "check-firmware-build"], ["check-firmware", "check-python"]),
}
PYTHON_SUITE = "check-python"


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a proportion k/n (a sample's score as an estimate of the
    score of the whole population of mutants)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / d
    return max(0.0, c - h), min(1.0, c + h)


# --------------------------------------------------------------------------- tokenizer

_TOKEN = re.compile(r"""
    (?P<ws>\s+)
  | (?P<comment>/\*.*?\*/|//[^\n]*)
  | (?P<string>"(?:\\.|[^"\\\n])*")
  | (?P<char>'(?:\\.|[^'\\\n])+')
  | (?P<number>(?:0[xX][0-9a-fA-F]+|(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)[uUlLfF]*)
  | (?P<ident>[A-Za-z_]\w*)
  | (?P<op><<=|>>=|->|\+\+|--|<<|>>|<=|>=|==|!=|&&|\|\||[-+*/%&|^]=|[-+*/%<>=!&|^~?:;,.(){}\[\]])
""", re.S | re.X)

TYPE_WORDS = {"void", "char", "short", "int", "long", "float", "double", "signed", "unsigned",
              "const", "volatile", "static", "struct", "union", "enum", "extern", "register",
              "inline", "_Bool", "bool", "size_t", "typedef"}
KEYWORDS = TYPE_WORDS | {"if", "else", "for", "while", "do", "switch", "case", "default", "break",
                         "continue", "return", "goto", "sizeof"}


@dataclasses.dataclass
class Tok:
    kind: str
    text: str
    start: int
    end: int
    line: int


def tokenize(src: str) -> list[Tok]:
    """The tokens of a C source, without whitespace, comments and preprocessor lines."""
    toks: list[Tok] = []
    pos, line = 0, 1
    while pos < len(src):
        if src[pos] == "#" and src[src.rfind("\n", 0, pos) + 1:pos].strip() == "":
            end = pos  # a preprocessor line, with its continuations: not mutated
            while True:
                nl = src.find("\n", end)
                if nl < 0:
                    end = len(src)
                    break
                if src[nl - 1] != "\\":
                    end = nl
                    break
                end = nl + 1
            line += src.count("\n", pos, end)
            pos = end
            continue
        m = _TOKEN.match(src, pos)
        if m is None:
            raise ValueError(f"line {line}: cannot tokenize {src[pos:pos + 20]!r}")
        kind = m.lastgroup or "op"
        text = m.group()
        if kind not in ("ws", "comment"):
            toks.append(Tok(kind, text, pos, m.end(), line))
        line += text.count("\n")
        pos = m.end()
    return toks


# --------------------------------------------------------------------------- mutants

@dataclasses.dataclass
class Mutant:
    path: str      # relative to the root
    start: int
    end: int
    repl: str
    op: str
    line: int
    orig: str

    def apply(self, src: str) -> str:
        return src[:self.start] + self.repl + src[self.end:]

    def key(self, src: str) -> str:
        """File, operator and the mutated line before and after: how equivalent.txt names it."""
        ls = src.rfind("\n", 0, self.start) + 1
        le = src.find("\n", self.end)
        le = len(src) if le < 0 else le
        before = " ".join(src[ls:le].split())
        after = " ".join((src[ls:self.start] + self.repl + src[self.end:le]).split())
        return f"{self.path} | {self.op} | {before} | {after}"

    def label(self) -> str:
        return f"{self.path}:{self.line} {self.op}: `{self.orig}` -> `{self.repl}`"


ROR = {"<": "<=", "<=": "<", ">": ">=", ">=": ">", "==": "!=", "!=": "=="}
LCR = {"&&": "||", "||": "&&"}
AOR = {"+": "-", "-": "+", "*": "/", "/": "*"}
_VALUE_END = {"ident", "number", "char", "string"}


def _is_value_end(t: Tok) -> bool:
    """Whether a token can end an operand (so that an operator after it is binary)."""
    if t.kind in _VALUE_END:
        return t.text not in KEYWORDS
    return t.text in (")", "]")


def _is_type_name(t: Tok) -> bool:
    return t.kind == "ident" and (t.text in TYPE_WORDS or t.text.endswith("_t"))


def _int_literal(text: str) -> tuple[int, str, int] | None:
    m = re.fullmatch(r"(0[xX][0-9a-fA-F]+|\d+)([uUlL]*)", text)
    if not m:
        return None
    base = 16 if m.group(1)[:2].lower() == "0x" else (8 if len(m.group(1)) > 1 and m.group(1)[0] == "0" else 10)
    return int(m.group(1), base), m.group(2), base


def _real_text(v: float, suffix: str) -> str:
    s = repr(v)
    if "e" not in s and "." not in s:
        s += ".0"
    return s + suffix


def _matching(toks: list[Tok], i: int) -> int:
    """The index of the bracket closing toks[i]."""
    open_, close = toks[i].text, {"(": ")", "[": "]", "{": "}"}[toks[i].text]
    depth = 0
    for j in range(i, len(toks)):
        if toks[j].text == open_:
            depth += 1
        elif toks[j].text == close:
            depth -= 1
            if depth == 0:
                return j
    raise ValueError(f"line {toks[i].line}: unbalanced {open_}")


def generate(path: str, src: str) -> list[Mutant]:
    """Every mutant of one C source (path relative to the root)."""
    toks = tokenize(src)
    out: list[Mutant] = []
    depth = 0             # brace depth: > 0 inside a function body or an initializer
    func_depth = None     # the brace depth at which the current function body opened
    paren = 0
    enum_depth = None     # constants in an enum are mutated too; statements are not

    def add(t: Tok, repl: str, op: str) -> None:
        out.append(Mutant(path, t.start, t.end, repl, op, t.line, t.text))

    for i, t in enumerate(toks):
        prev = toks[i - 1] if i else None
        if t.text == "{":
            if func_depth is None and depth == 0 and prev is not None and prev.text == ")":
                func_depth = depth + 1
            if prev is not None and (prev.text == "enum" or (i >= 2 and toks[i - 2].text == "enum")):
                enum_depth = depth + 1
            depth += 1
        elif t.text == "}":
            if depth == enum_depth:
                enum_depth = None
            depth -= 1
            if func_depth is not None and depth < func_depth:
                func_depth = None
        elif t.text == "(":
            paren += 1
        elif t.text == ")":
            paren -= 1
        in_func = func_depth is not None
        if t.kind == "op" and in_func:
            if t.text in ROR and prev is not None and _is_value_end(prev):
                add(t, ROR[t.text], "ror")
            elif t.text in LCR:
                a, b = _operand_span(toks, i, -1), _operand_span(toks, i, +1)
                repl = "(" + src[toks[a].start:t.start] + LCR[t.text] + src[t.end:toks[b].end] + ")"
                out.append(Mutant(path, toks[a].start, toks[b].end, repl, "lcr", t.line, src[toks[a].start:toks[b].end]))
            elif t.text in AOR and prev is not None and _is_value_end(prev) and not _is_type_name(prev):
                if t.text == "*" and prev.kind == "ident" and i >= 2 and toks[i - 2].text in ("(", ",", "{", ";", "}") \
                        and i + 1 < len(toks) and toks[i + 1].kind == "ident" and i + 2 < len(toks) \
                        and toks[i + 2].text in ("=", ";", ",", ")", "["):
                    pass  # "T *p = ..." with a type T of another spelling: a declaration
                else:
                    add(t, AOR[t.text], "aor")
        if t.kind == "number" and (in_func or depth > 0):
            if prev is not None and prev.text == "[" and i + 2 < len(toks) and toks[i + 1].text == "]" \
                    and toks[i + 2].text in ("=", ";", "[", ",", ")"):
                continue  # an array size in a declaration (larger: no change; smaller: does not compile)
            iv = _int_literal(t.text)
            if iv is not None:
                v, suf, base = iv
                fmt = (lambda x: hex(x)) if base == 16 else str
                add(t, fmt(v + 1) + suf, "const")
                if v > 0 and not ("u" in suf.lower() and v == 0):
                    add(t, fmt(v - 1) + suf, "const")
            else:
                m = re.fullmatch(r"(.*?)([fFlL]*)", t.text)
                assert m is not None
                v = float(m.group(1))
                if v != 0.0:
                    add(t, _real_text(v * 1.02, m.group(2)), "const")
                    add(t, _real_text(v * 0.98, m.group(2)), "const")
        if in_func and t.text == "if" and i + 1 < len(toks) and toks[i + 1].text == "(":
            j = _matching(toks, i + 1)
            a, b = toks[i + 1], toks[j]
            cond = src[a.end:b.start]
            out.append(Mutant(path, a.start, b.end, "(!(" + cond + "))", "neg", t.line, src[a.start:b.end]))
    out.extend(_statements(path, src, toks))
    return out


def _statements(path: str, src: str, toks: list[Tok]) -> list[Mutant]:
    """Expression statements inside function bodies, each one deleted."""
    out: list[Mutant] = []
    depth, func_depth, paren = 0, None, 0
    for i, t in enumerate(toks):
        prev = toks[i - 1] if i else None
        if t.text == "{":
            if func_depth is None and depth == 0 and prev is not None and prev.text == ")":
                func_depth = depth + 1
            depth += 1
            continue
        if t.text == "}":
            depth -= 1
            if func_depth is not None and depth < func_depth:
                func_depth = None
            continue
        if t.text == "(":
            paren += 1
        elif t.text == ")":
            paren -= 1
        if func_depth is None or paren != 0 or prev is None:
            continue
        starts = prev.text in (";", "{", "}") or (prev.text == "else") or \
            (prev.text == ")" and _closes_control(toks, i - 1))
        if not starts:
            continue
        if not (t.kind == "ident" and t.text not in KEYWORDS) and t.text not in ("*", "++", "--"):
            continue
        nxt = toks[i + 1] if i + 1 < len(toks) else None
        if t.kind == "ident" and nxt is not None and (nxt.kind == "ident" or nxt.text == "*" and _is_type_name(t)):
            continue  # a declaration
        if _is_type_name(t) or (nxt is not None and nxt.text == ":"):
            continue  # a declaration or a label
        if t.kind == "ident" and nxt is not None and nxt.text == "=":
            continue  # "x = ...;" to a plain variable: without it x is read uninitialised (not a bug
            # that a test can see, and -Werror=maybe-uninitialized rejects most): stores through
            # s->x, *p, a[i] and calls are deleted
        # the statement ends at the next ';' at this paren depth
        j, p = i, 0
        while j < len(toks):
            if toks[j].text == "(":
                p += 1
            elif toks[j].text == ")":
                p -= 1
            elif toks[j].text in ("{", "}"):
                break
            elif toks[j].text == ";" and p == 0:
                break
            j += 1
        if j >= len(toks) or toks[j].text != ";":
            continue
        body = src[t.start:toks[j].start]
        # compiled but never run (so that what it names stays used: no unused-variable errors), and a
        # statement still (a brace-less if/else body keeps one; a block takes no else of its own)
        out.append(Mutant(path, t.start, toks[j].end, "{ if (0) { " + body + "; } }", "sdl", t.line, body + ";"))
    return out


_OPERAND_STOP = {"&&", "||", ",", "?", ":", "=", ";", "{", "}", "return"}


def _operand_span(toks: list[Tok], i: int, step: int) -> int:
    """The index of the last token of the operand of the connector toks[i] on one side (step -1:
    left, +1: right), so that a swapped connector gets its two operands in parentheses (a || b && c
    would not compile with -Werror=parentheses, and would not mean one swapped connector)."""
    opn, cls = ("(", ")") if step > 0 else (")", "(")
    depth, j = 0, i + step
    while 0 <= j < len(toks):
        tx = toks[j].text
        if tx == opn:
            depth += 1
        elif tx == cls:
            if depth == 0:
                break
            depth -= 1
        elif depth == 0 and tx in _OPERAND_STOP:
            break
        j += step
    return j - step


def _closes_control(toks: list[Tok], k: int) -> bool:
    """Whether toks[k] (a ')') closes the condition of if/while/for."""
    depth = 0
    for j in range(k, -1, -1):
        if toks[j].text == ")":
            depth += 1
        elif toks[j].text == "(":
            depth -= 1
            if depth == 0:
                return j > 0 and toks[j - 1].text in ("if", "while", "for")
    return False


def collect(targets: list[str]) -> list[Mutant]:
    files: list[Path] = []
    for t in targets:
        p = (ROOT / t).resolve()
        if p.is_dir():
            files += sorted(p.rglob("*.c"))
        elif p.is_file():
            files.append(p)
        else:
            raise SystemExit(f"mutate_c: no such file or directory: {t}")
    muts: list[Mutant] = []
    for f in files:
        rel = f.relative_to(ROOT).as_posix()
        muts += generate(rel, f.read_text())
    return muts


def top_dir(path: str) -> str:
    return path.split("/", 1)[0]


def report_dir(path: str) -> str:
    for d in DEFAULT_DIRS:
        if path.startswith(d + "/"):
            return d
    return str(Path(path).parent)


# --------------------------------------------------------------------------- running

class Scratch:
    """A copy of the tree (tracked and untracked, not ignored files; the build directory
    with its time stamps so that the first build is incremental; .venv as a link)."""

    def __init__(self, keep: bool = False):
        self.dir = Path(tempfile.mkdtemp(prefix="assg-mutate-"))
        self.keep = keep
        files = subprocess.run(["git", "ls-files", "-z", "-co", "--exclude-standard"], cwd=ROOT,
                               check=True, capture_output=True).stdout.decode().split("\0")
        for f in files:
            if not f:
                continue
            src = ROOT / f
            if not src.is_file() and not src.is_symlink():
                continue
            dst = self.dir / f
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst, follow_symlinks=False)
        if (ROOT / "build").is_dir():
            shutil.copytree(ROOT / "build", self.dir / "build", symlinks=True,
                            ignore=shutil.ignore_patterns("test-logs", "check-logs", "fuzz-*", "arm", "stm32*"))
        if (ROOT / ".venv").exists():
            (self.dir / ".venv").symlink_to(ROOT / ".venv")
        # a test lists the committed files with git ls-files: the copy gets an index of its own
        subprocess.run(["git", "init", "-q"], cwd=self.dir, check=True)
        subprocess.run(["git", "add", "-A"], cwd=self.dir, check=True)

    def stub_deps(self) -> None:
        """scripts/deps.sh checks the machine (packages, the venv), which no mutant changes, and
        takes seconds to minutes on a busy machine: the runner runs it once
        (--check) in the working tree, and in the scratch copy it is a no-op."""
        d = self.dir / "scripts" / "deps.sh"
        d.write_text("#!/bin/sh\n# mutate_c: the machine was checked by the baseline make check\nexit 0\n")
        d.chmod(0o755)

    def close(self) -> None:
        if not self.keep:
            shutil.rmtree(self.dir, ignore_errors=True)


_RUNNING: set[subprocess.Popen] = set()  # the make commands running now (killed on an interrupt)
_STOPPING = False


def run(cmd: list[str], cwd: Path, timeout: float, log: Path) -> str:
    """'ok', 'fail', 'timeout' or 'interrupted'. The command runs in its own process group,
    killed whole on a timeout or an interrupt."""
    if _STOPPING:
        return "interrupted"
    with open(log, "ab") as lf:
        lf.write(("\n$ " + " ".join(cmd) + "\n").encode())
        lf.flush()
        p = subprocess.Popen(cmd, cwd=cwd, stdout=lf, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             start_new_session=True)
        _RUNNING.add(p)
        try:
            rc = p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            return "timeout"
        except BaseException:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            raise
        finally:
            _RUNNING.discard(p)
    if _STOPPING:
        return "interrupted"
    return "ok" if rc == 0 else "fail"


def _kill_running() -> None:
    global _STOPPING
    _STOPPING = True
    for p in list(_RUNNING):
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def make(targets: list[str], jobs: int = 1) -> list[str]:
    return ["make", "--no-print-directory", f"-j{jobs}", *targets]


def touch_newer(path: Path) -> None:
    """Make the file newer than anything built from it (time stamps of one second resolution)."""
    t = time.time() + 2
    os.utime(path, (t, t))


def test_mutant(m: Mutant, sc: Scratch, timeout: float, log: Path, full: bool = True) -> str:
    """'stillborn', 'killed' (a C suite failed), 'killed-full' (the Python tests failed), 'timeout'
    or 'survived'. Built once (make -j2, niced by the caller), then the suites that compile the
    file, cheapest first; full=False leaves the Python tests out."""
    f = sc.dir / m.path
    orig = f.read_text()
    build, suites = SUITES[top_dir(m.path)]
    try:
        f.write_text(m.apply(orig))
        touch_newer(f)
        r = run(make(build, jobs=2), sc.dir, timeout, log)
        if r in ("timeout", "interrupted"):
            return r
        if r == "fail":
            return "stillborn"
        for suite in suites:
            if suite == PYTHON_SUITE and not full:
                continue
            r = run(make([suite]), sc.dir, timeout, log)
            if r != "ok":
                return {"fail": "killed-full" if suite == PYTHON_SUITE else "killed", "timeout": "timeout",
                        "interrupted": "interrupted"}[r]
        return "survived"
    finally:
        f.write_text(orig)
        touch_newer(f)


def load_equivalent() -> dict[str, str]:
    """tests/mutation/equivalent.txt: a reason line "# why: ..." above each key line."""
    eq: dict[str, str] = {}
    if not EQUIVALENT_FILE.exists():
        return eq
    why = ""
    for raw in EQUIVALENT_FILE.read_text().splitlines():
        s = raw.strip()
        if s.startswith("# why:"):
            why = s[len("# why:"):].strip()
        elif s and not s.startswith("#"):
            eq[s] = why or "(no reason given)"
            why = ""
    return eq


_TREE: tuple[str, str] = ("", "")  # the commit the scratch copies were made from, and its uncommitted changes


def _tree_state() -> tuple[str, str]:
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                           capture_output=True, text=True).stdout.strip()
    return rev, dirty


def write_report(out: Path, argv: list[str], results: list[tuple[Mutant, str]], population: dict[str, int],
                 srcs: dict[str, str]) -> None:
    eq = load_equivalent()
    rev, dirty = _TREE
    lines = ["## C mutants (scripts/mutate_c.py)", "",
             f"Command: `{' '.join(argv)}` on commit {rev}{' (with uncommitted changes)' if dirty else ''}.", "",
             "Kill criterion: `make check` fails. Score = killed / (killed + survived), equivalent survivors "
             "(tests/mutation/equivalent.txt) left out; stillborn = does not compile (not counted).", "",
             "Interval: the 95 % Wilson interval of the score of all the directory's mutants, estimated from the "
             "sample run (n = killed + survived).", "",
             "| directory | mutants | run | stillborn | killed (C suites) | killed (Python tests) | "
             "timeout | survived | equivalent | score | 95 % interval |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    dirs = sorted({report_dir(m.path) for m, _ in results} | set(population))
    for d in dirs:
        rs = [(m, r) for m, r in results if report_dir(m.path) == d]
        n = {k: sum(1 for m, r in rs if r == k) for k in ("stillborn", "killed", "killed-full", "timeout", "survived")}
        equiv = sum(1 for m, r in rs if r == "survived" and m.key(srcs[m.path]) in eq)
        surv = n["survived"] - equiv
        killed = n["killed"] + n["killed-full"] + n["timeout"]
        score = f"{100.0 * killed / (killed + surv):.1f} %" if killed + surv else "-"
        lo, hi = wilson(killed, killed + surv)
        ival = f"{100 * lo:.1f}–{100 * hi:.1f} % (n = {killed + surv})" if killed + surv else "-"
        lines.append(f"| {d} | {population.get(d, 0)} | {len(rs)} | {n['stillborn']} | {n['killed']} | "
                     f"{n['killed-full']} | {n['timeout']} | {surv} | {equiv} | {score} | {ival} |")
    lines.append("")
    surv = [m for m, r in results if r == "survived"]
    lines.append("### Survivors" if surv else "### Survivors: none")
    lines.append("")
    for m in surv:
        k = m.key(srcs[m.path])
        lines.append(f"- {m.label()}" + (f" — equivalent: {eq[k]}" if k in eq else " — NOT KILLED"))
        lines.append(f"  - key: `{k}`")
    lines.append("")
    timeouts = [m for m, r in results if r == "timeout"]
    if timeouts:
        lines += ["### Timeouts (counted as killed)", ""] + [f"- {m.label()}" for m in timeouts] + [""]
    _replace_block(out, "mutate_c", "\n".join(lines) + "\n")


def write_mutmut_report(results: Path, out: Path, command: str) -> None:
    """The Python section of the report from `mutmut results` (lines "NAME: STATUS")."""
    counts: dict[str, int] = {}
    survivors: list[str] = []
    for ln in results.read_text().splitlines() if results.exists() else []:
        m = re.match(r"\s*([\w.\[\]-]+__mutmut_\d+): (.+)$", ln)
        if m:
            st = m.group(2).strip()
            counts[st] = counts.get(st, 0) + 1
            if st == "survived":
                survivors.append(m.group(1))
    killed, surv = counts.get("killed", 0) + counts.get("timeout", 0), counts.get("survived", 0)
    lines = ["## Python mutants (mutmut, scripts/mutation_py.sh)", "", f"Command: `{command}`.", ""]
    if not counts:
        lines += [f"No mutmut result in {results} (see build/mutation/mutmut-run.log).", ""]
    else:
        lines += ["| status | mutants |", "|---|---|"] + [f"| {k} | {v} |" for k, v in sorted(counts.items())]
        score = f"{100.0 * killed / (killed + surv):.1f} %" if killed + surv else "-"
        lines += ["", f"Score (killed incl. timeouts / (killed + survived)): {score}", ""]
        lines += ["### Python survivors", ""] + [f"- {n}" for n in survivors] + [""]
    _replace_block(out, "mutmut", "\n".join(lines) + "\n")


def _replace_block(out: Path, name: str, text: str) -> None:
    marker_b, marker_e = f"<!-- {name}: begin -->", f"<!-- {name}: end -->"
    old = out.read_text() if out.exists() else "# Mutation testing\n\n"
    block = f"{marker_b}\n{text}{marker_e}\n"
    if marker_b in old and marker_e in old:
        new = old[:old.index(marker_b)] + block + old[old.index(marker_e) + len(marker_e) + 1:]
    else:
        new = old.rstrip("\n") + "\n\n" + block
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(new)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("targets", nargs="*", default=list(DEFAULT_DIRS), help="files or directories (default: %(default)s)")
    ap.add_argument("--list", action="store_true", help="print the mutants, run nothing")
    ap.add_argument("--sample", type=int, default=0, help="run N mutants drawn at random (0: all)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--op", action="append", help="only these operators (ror lcr aor const sdl neg)")
    ap.add_argument("--match", action="append", help="only mutants whose label (FILE:LINE OP: ...) contains this")
    ap.add_argument("-j", "--jobs", type=int, default=1, help="scratch copies run side by side")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per make command of a mutant")
    ap.add_argument("--out", type=Path, default=None, help="the report (e.g. results/mutation.md)")
    ap.add_argument("--keep", action="store_true", help="keep the scratch copies (their paths are printed)")
    ap.add_argument("--mutmut-report", type=Path, metavar="RESULTS",
                    help="only write the Python section of --out from this `mutmut results` output")
    a = ap.parse_args(argv[1:])
    if a.mutmut_report is not None:
        write_mutmut_report(a.mutmut_report, a.out or ROOT / "results" / "mutation.md", "make mutation-py")
        return 0

    muts = collect(a.targets)
    if a.op:
        muts = [m for m in muts if m.op in a.op]
    if a.match:
        muts = [m for m in muts if any(t in m.label() for t in a.match)]
    srcs = {p: (ROOT / p).read_text() for p in {m.path for m in muts}}
    population: dict[str, int] = {}
    for m in muts:
        population[report_dir(m.path)] = population.get(report_dir(m.path), 0) + 1
    if a.sample:  # N per directory (each directory's score gets its own interval)
        rng = random.Random(a.seed)
        chosen = []
        for d in sorted(population):
            of_d = [m for m in muts if report_dir(m.path) == d]
            chosen += rng.sample(of_d, min(a.sample, len(of_d)))
    else:
        chosen = list(muts)
    chosen.sort(key=lambda m: (m.path, m.start, m.op))
    if a.list:
        for m in chosen:
            print(m.label())
        print(f"{len(chosen)} of {len(muts)} mutants", file=sys.stderr)
        return 0
    print(f"mutate_c: {len(chosen)} of {len(muts)} mutants, {a.jobs} at a time", flush=True)

    from concurrent.futures import ThreadPoolExecutor
    import queue
    scratches: "queue.Queue[Scratch]" = queue.Queue()
    all_sc: list[Scratch] = []
    results: list[tuple[Mutant, str]] = []
    logdir = ROOT / "build" / "mutation"
    logdir.mkdir(parents=True, exist_ok=True)
    deps = subprocess.run([str(ROOT / "scripts" / "deps.sh"), "--check"], cwd=ROOT, capture_output=True, text=True)
    if deps.returncode != 0:
        print(f"mutate_c: this machine misses what make check needs (run `make deps`):\n{deps.stdout}{deps.stderr}",
              file=sys.stderr)
        return 2
    global _TREE
    _TREE = _tree_state()
    try:
        for k in range(a.jobs):
            sc = Scratch(a.keep)
            all_sc.append(sc)
            log = logdir / f"baseline-{k}.log"
            log.write_text("")
            print(f"mutate_c: scratch copy {sc.dir}: make check on the unmutated tree (log {log})", flush=True)
            sc.stub_deps()
            if run(make(["check"]), sc.dir, a.timeout * 3, log) != "ok":
                print(f"mutate_c: make check fails on the unmutated tree: see {log}", file=sys.stderr)
                return 2
            scratches.put(sc)

        def one(idx_m: tuple[int, Mutant]) -> tuple[Mutant, str]:
            idx, m = idx_m
            sc = scratches.get()
            try:
                log = logdir / f"mutant-{idx:04d}.log"
                log.write_text(m.label() + "\n")
                r = test_mutant(m, sc, a.timeout, log)
            finally:
                scratches.put(sc)
            print(f"[{idx + 1}/{len(chosen)}] {r:11s} {m.label()}", flush=True)
            return m, r

        ex = ThreadPoolExecutor(max_workers=a.jobs)
        try:
            for res in ex.map(one, enumerate(chosen)):
                if res[1] != "interrupted":
                    results.append(res)
        except KeyboardInterrupt:
            _kill_running()  # the make of each running mutant, at once; the rest never starts
            ex.shutdown(wait=True, cancel_futures=True)
            raise
        ex.shutdown(wait=True)
    except KeyboardInterrupt:
        print("mutate_c: interrupted; the working tree was never written (the mutants done so far are "
              "reported)", file=sys.stderr)
    finally:
        for sc in all_sc:
            sc.close()
    if a.out is not None and results:
        write_report(a.out, ["scripts/mutate_c.py", *argv[1:]], results, population, srcs)
        print(f"mutate_c: report in {a.out}")
    survived = [m for m, r in results if r == "survived"]
    for m in survived:
        print("SURVIVED", m.label())
    print_scores(results, srcs)
    return 0


def print_scores(results: list[tuple[Mutant, str]], srcs: dict[str, str]) -> None:
    """Each directory's score and its 95 % interval, on stdout."""
    eq = load_equivalent()
    for d in sorted({report_dir(m.path) for m, _ in results}):
        rs = [(m, r) for m, r in results if report_dir(m.path) == d]
        killed = sum(1 for _, r in rs if r in ("killed", "killed-full", "timeout"))
        surv = sum(1 for m, r in rs if r == "survived" and m.key(srcs[m.path]) not in eq)
        n = killed + surv
        if n:
            lo, hi = wilson(killed, n)
            print(f"mutate_c: {d}: score {100.0 * killed / n:.1f} % ({killed} of {n}), 95 % interval "
                  f"{100 * lo:.1f}–{100 * hi:.1f} %")
        else:
            print(f"mutate_c: {d}: no mutant counted")


if __name__ == "__main__":
    sys.exit(main(sys.argv))
