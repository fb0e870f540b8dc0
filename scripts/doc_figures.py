#!/usr/bin/env python3
"""The guide's figures from the generated files: check them, or write them.

A figure that a generated file holds (results/*.md, written by make bench, make test-target, ...) is not
copied into a page of docs/ by hand, where it goes stale: the page marks it, and this script fills it in.

  <!-- fig results/bench_target.md "app tick (ASSG)" 1 -->4251.4<!-- /fig -->
      the cell of column 1 (0 is the row's label) of the table row whose first cell is "app tick (ASSG)"

  <!-- include results/bench_target.md "| controller |" "| app tick (ASSG) |" -->
  ...
  <!-- /include -->
      the lines of the file from the first one that starts with the first text to the next one that starts
      with the second, verbatim

  scripts/doc_figures.py            check: every marked figure equals its source (exit 1 and a list if not),
                                    no figure of the instruction tables is written in a page unmarked, and
                                    no instruction count with decimals ("4 245.5 instructions") is typed in
  scripts/doc_figures.py --write    fill the marked figures in from their sources

tests/python/test_docs.py runs the check.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIG = re.compile(r'<!-- fig (\S+) "([^"]+)" (\d+) -->(.*?)<!-- /fig -->')
INCLUDE = re.compile(r'<!-- include (\S+) "([^"]+)" "([^"]+)" -->\n(.*?)<!-- /include -->', re.S)
#: the generated files whose figures must not be copied unmarked (instruction counts per step and per tick)
GUARDED = ("results/bench_target.md", "results/bench.md")


class SourceError(Exception):
    pass


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def figure(src: str, label: str, col: int) -> str:
    text = (ROOT / src).read_text()
    for line in text.splitlines():
        if line.startswith("|"):
            cells = _cells(line)
            if cells and cells[0] == label:
                if col >= len(cells):
                    raise SourceError(f"{src}: row {label!r} has no column {col}")
                return cells[col]
    raise SourceError(f"{src}: no table row {label!r}")


def included(src: str, first: str, last: str) -> str:
    lines = (ROOT / src).read_text().splitlines()
    try:
        a = next(i for i, ln in enumerate(lines) if ln.startswith(first))
        b = next(i for i in range(a, len(lines)) if lines[i].startswith(last))
    except StopIteration:
        raise SourceError(f"{src}: no lines from {first!r} to {last!r}") from None
    return "\n".join(lines[a:b + 1]) + "\n"


def render(text: str) -> str:
    text = FIG.sub(lambda m: f'<!-- fig {m[1]} "{m[2]}" {m[3]} -->{figure(m[1], m[2], int(m[3]))}<!-- /fig -->',
                   text)
    return INCLUDE.sub(lambda m: f'<!-- include {m[1]} "{m[2]}" "{m[3]}" -->\n{included(m[1], m[2], m[3])}'
                                 f'<!-- /include -->', text)


def pages() -> list[Path]:
    return [ROOT / "README.md"] + sorted(p for p in (ROOT / "docs").glob("*.md") if p.name != "can.md")


def guarded_figures() -> set[str]:
    """The figures (4 or more significant digits, with a decimal point) of the guarded files' tables."""
    out: set[str] = set()
    for src in GUARDED:
        for line in (ROOT / src).read_text().splitlines():
            if line.startswith("|"):
                for c in _cells(line)[1:]:
                    if re.fullmatch(r"\d+\.\d+", c) and len(c.replace(".", "").lstrip("0")) >= 4:
                        out.add(c)
    return out


def problems(files: list[Path] | None = None) -> list[str]:
    """What is wrong with the figures of ``files`` (default: the guide's pages), one line each."""
    out = []
    guarded = guarded_figures()
    for p in pages() if files is None else files:
        text = p.read_text()
        rel = p.relative_to(ROOT) if p.is_relative_to(ROOT) else p
        try:
            want = render(text)
        except SourceError as e:
            out.append(f"{rel}: {e}")
            continue
        if want != text:
            for i, (a, b) in enumerate(zip(text.splitlines(), want.splitlines()), 1):
                if a != b:
                    out.append(f"{rel}:{i}: a marked figure differs from its source (scripts/doc_figures.py "
                               f"--write): {a.strip()[:120]}")
                    break
        bare = INCLUDE.sub("", FIG.sub("", text))
        for line in bare.splitlines():
            # a number of its own: not a part of a dotted one such as an IPv4 address (239.74.163.2)
            for n in re.findall(r"(?<!\d)(?<!\d\.)\d[\d \u202f,]*\.\d+(?!\.?\d)", line):
                k = re.sub(r"[ \u202f,]", "", n)
                if k in guarded:
                    out.append(f"{rel}: the figure {n.strip()} of {' or '.join(GUARDED)} is copied unmarked "
                               f"(mark it: <!-- fig ... -->): {line.strip()[:100]}")
            # a measured instruction count (a figure with decimals) comes from a generated file, even a stale one
            for n in re.findall(r"(\d[\d \u202f,]*\.\d+)\s*(?:k\s*)?instructions", line):
                if re.sub(r"[ \u202f,]", "", n) not in guarded:
                    out.append(f"{rel}: the instruction count {n.strip()} is typed in, not taken from "
                               f"{' or '.join(GUARDED)} (mark it: <!-- fig ... -->): {line.strip()[:100]}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="fill the marked figures in from their sources")
    args = ap.parse_args(argv)
    if args.write:
        for p in pages():
            text = p.read_text()
            new = render(text)
            if new != text:
                p.write_text(new)
                print(f"doc_figures: wrote {p.relative_to(ROOT)}")
        return 0
    bad = problems()
    for b in bad:
        print(b, file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
