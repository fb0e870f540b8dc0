"""Where a result comes from: input hashes, run ids and the study's cell cache
(docs/results.md, "Where a result comes from"; issue 19, items 6 and 7).

- :func:`inputs_hash` is the SHA-256 of a set of files' contents (and of any extra JSON
  data): two runs with the same hash ran the same code on the same inputs.
- :func:`code_files` lists the code a tuning run depends on: the SIL runners (both builds:
  the binaries, which are their sources compiled with their flags), the tuner's Python
  modules and the parameter schema with its generator.
- :func:`new_run_id` names one run of ``make study`` / ``make sil`` / ``make tune``; every
  file a run writes quotes it, so files of different runs are told apart.
- :class:`CellCache` keeps one result per key as a JSON file, written atomically (a
  complete temporary file renamed into place), so that an interrupted study loses at most
  the cells still running.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import os
import tempfile
import uuid
from pathlib import Path
from typing import Any, Iterable, Mapping

#: the Python modules (tools/assg_tools/) whose code decides what a tuning run computes
TUNING_MODULES = ("tune.py", "linear.py", "silrun.py", "schema.py", "ini_text.py")
#: the other files of the repository that decide it (the schema and its reader)
TUNING_FILES = ("params/schema.toml", "firmware/tools/gen_schema.py")


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _jsonable(x: Any) -> Any:
    """For json.dumps: numpy scalars as Python numbers, paths as strings."""
    if isinstance(x, Path):
        return str(x)
    if hasattr(x, "item"):
        return x.item()
    if isinstance(x, (set, frozenset)):
        return sorted(x)
    raise TypeError(f"not JSON: {type(x).__name__}")


def canonical(data: Any) -> str:
    """One text per value: sorted keys, no spaces, floats by repr (exact)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), default=_jsonable)


def inputs_hash(files: Mapping[str, str | Path] | Iterable[str | Path] = (), extra: Any = None) -> str:
    """SHA-256 over the named files' contents (name -> path; a list: the paths are the names)
    and ``extra`` (any JSON data).  A missing file raises FileNotFoundError."""
    named = dict(files) if isinstance(files, Mapping) else {str(p): p for p in files}
    parts = {name: file_sha256(p) for name, p in sorted(named.items())}
    return hashlib.sha256(canonical({"files": parts, "extra": extra}).encode()).hexdigest()


def code_files(root: Path, binary: Path) -> dict[str, Path]:
    """The code of a tuning run: the float runner and the fixed one next to it, the tuner's
    modules and the schema (name -> path)."""
    pkg = Path(__file__).resolve().parent
    out = {"sil:float": Path(binary), "sil:fixed": Path(binary).with_name(Path(binary).name + "-fixed")}
    out.update({f"tools/assg_tools/{m}": pkg / m for m in TUNING_MODULES})
    out.update({f: Path(root) / f for f in TUNING_FILES})
    return out


def new_run_id(now: _dt.datetime | None = None) -> str:
    """A run's name: its UTC start and 8 random hex digits (20261225T0912Z-1a2b3c4d)."""
    t = (now or _dt.datetime.now(_dt.timezone.utc)).strftime("%Y%m%dT%H%MZ")
    return f"{t}-{uuid.uuid4().hex[:8]}"


def stamp(run_id: str, digest: str) -> str:
    """The line a generated file quotes (Markdown, INI comments, JSON value)."""
    return f"run {run_id}, inputs sha256 {digest}"


def write_atomic(path: Path, body: str) -> None:
    """Write a complete temporary file next to ``path`` and rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(body)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


class CellCache:
    """Results by key (a hex digest), one JSON file each in ``directory`` (None: no cache).
    A file that does not parse counts as missing (it is recomputed and replaced)."""

    def __init__(self, directory: Path | None):
        self.dir = Path(directory) if directory is not None else None

    def path(self, key: str) -> Path:
        assert self.dir is not None
        return self.dir / key[:2] / f"{key}.json"

    def get(self, key: str) -> dict | None:
        if self.dir is None:
            return None
        try:
            v = json.loads(self.path(key).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        return v if isinstance(v, dict) and v.get("key") == key else None

    def put(self, key: str, value: Mapping[str, Any]) -> None:
        if self.dir is None:
            return
        body = json.dumps({**value, "key": key}, indent=1, default=_jsonable, allow_nan=True) + "\n"
        write_atomic(self.path(key), body)


def finite_or_none(x: float) -> float | None:
    return x if isinstance(x, float) and math.isfinite(x) else None
