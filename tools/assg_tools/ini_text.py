"""Edit the text of an INI file of the project (scenario, controller and plant files) without
breaking the reader's rules (host_sim/include/sim/ini_lines.h, docs/sil_reference.md "INI files"):
each section once, each key once in its section.  A key set here replaces the key's line where
the file has it, goes at the end of its section where the section has no such key, and a
section the file lacks is appended; comments and order are kept.
"""

from __future__ import annotations

import re
from typing import Mapping

_SECTION = re.compile(r"^\s*\[([^\]]*)\]")
_KEY = re.compile(r"^\s*([A-Za-z0-9_.\-]+)\s*=")


def set_keys(text: str, values: Mapping[str, Mapping[str, str]], comment: str = "") -> str:
    """``text`` with ``values[section][key]`` set (see the module doc); ``comment`` (without
    its ';') goes before the first line added to a section or before an appended section."""
    lines = text.splitlines()
    todo = {s: dict(kv) for s, kv in values.items() if kv}
    out: list[str] = []
    section: str | None = None
    last_key_at: dict[str, int] = {}  # index in out after the section's last entry

    for line in lines:
        m = _SECTION.match(line)
        if m:
            section = m.group(1).strip()
            out.append(line)
            last_key_at[section] = len(out)
            continue
        k = _KEY.match(line)
        if section is not None and k and not line.lstrip().startswith((";", "#")):
            key = k.group(1)
            if key in todo.get(section, {}):
                indent = line[: len(line) - len(line.lstrip())]
                line = f"{indent}{key} = {todo[section].pop(key)}"
            out.append(line)
            last_key_at[section] = len(out)
            continue
        out.append(line)

    # keys of sections the file has: after the section's last entry (from the end, so the
    # indices of the earlier sections stay valid)
    for sec in sorted((s for s in todo if s in last_key_at and todo[s]), key=lambda s: -last_key_at[s]):
        add = ([f"; {comment}"] if comment else []) + [f"{k} = {v}" for k, v in todo[sec].items()]
        at = last_key_at[sec]
        out[at:at] = add
        todo[sec] = {}
    for sec, kv in todo.items():
        if not kv:
            continue
        while out and not out[-1].strip():
            out.pop()
        out += [""] + ([f"; {comment}"] if comment else []) + [f"[{sec}]"] + [f"{k} = {v}" for k, v in kv.items()]
    return "\n".join(out) + "\n"


class IniError(ValueError):
    """A file that breaks the reader's rules: the message is "file:line: ..." as the runner's."""


_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")
#: host_sim/include/sim/ini_lines.h
LINE_MAX = 4095


def read_ini(path) -> dict[str, dict[str, str]]:
    """A file of the project as {section: {key: value}}, read by the rules of the C reader
    (host_sim/src/ini_lines.c): each section and key once, no key before the first section,
    no continuation lines, ``key = value`` only, a ';' after a blank starts a comment."""
    out: dict[str, dict[str, str]] = {}
    first: dict[tuple[str, str], int] = {}
    sec_line: dict[str, int] = {}
    section: str | None = None
    with open(path, encoding="utf-8-sig", newline="") as f:
        text = f.read()
    for n, raw in enumerate(text.split("\n"), 1):
        line = raw[:-1] if raw.endswith("\r") else raw
        if len(line) > LINE_MAX:
            raise IniError(f"{path}:{n}: the line is longer than {LINE_MAX} characters (the reader's limit)")
        s = line.strip(" \t")
        if not s or s[0] in ";#":
            continue
        s = re.sub(r"[ \t];.*$", "", s).rstrip(" \t")
        if s.startswith("["):
            if not s.endswith("]") or not _NAME.match(s[1:-1]):
                raise IniError(f"{path}:{n}: '{s}': expected a section header [name]")
            section = s[1:-1]
            if section in sec_line:
                raise IniError(f"{path}:{n}: [{section}]: repeated section header (first at line {sec_line[section]})")
            sec_line[section] = n
            out[section] = {}
            continue
        if "=" not in s:
            raise IniError(f"{path}:{n}: '{s}': expected 'key = value', '[section]' or a comment"
                           + (" (continuation lines are not read)" if line[:1] in " \t" else ""))
        key, value = (x.strip(" \t") for x in s.split("=", 1))
        if section is None:
            raise IniError(f"{path}:{n}: {key}: a key before the first [section]")
        if not _NAME.match(key):
            raise IniError(f"{path}:{n}: [{section}] {key}: not a key name (letters, digits, '_', '.', '-')")
        if (section, key) in first:
            raise IniError(f"{path}:{n}: [{section}] {key}: repeated key (first at line {first[section, key]})")
        first[section, key] = n
        out[section][key] = value
    return out
