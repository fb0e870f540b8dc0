"""The controller parameter schema, params/schema.toml (docs/architecture.md, "The parameter schema").

One list of every controller parameter: its section and key, unit, range, users, type,
firmware page member, library cfg field and the tuner's treatment.  The C tables of the SIL
reader and the firmware are generated from it (firmware/tools/gen_schema.py); this module
reads it for the Python tools with the generator's own checks, so both see the same schema.
"""

from __future__ import annotations

import functools
import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import silrun

SCHEMA = "params/schema.toml"
GENERATOR = "firmware/tools/gen_schema.py"


@dataclass(frozen=True)
class Param:
    """One parameter of the schema (the fields of params/schema.toml, defaults filled in)."""

    name: str                 # "section.key"
    id: str
    unit: str
    lo: float
    hi: float
    users: tuple[str, ...]
    type: str                 # real | coef | u32
    firmware: bool
    tune: str                 # log | linear | fixed | derived
    start: float | None
    search: Any               # [lo, hi], a symbolic name ("ksg") or None
    search_lo: float | None
    off: bool
    why: str
    fw_block: int = 1         # 2: firmware id after all others' (added after the first release)


@dataclass(frozen=True)
class Schema:
    controllers: dict[str, dict[str, Any]]
    params: dict[str, Param]
    coordinates: dict[str, dict[str, Any]]

    def of(self, controller: str) -> list[Param]:
        """The parameters of one controller, in the schema's order."""
        return [p for p in self.params.values() if controller in p.users]

    def ranges(self) -> dict[str, tuple[float, float]]:
        return {k: (p.lo, p.hi) for k, p in self.params.items()}


def _generator(root: Path):
    spec = importlib.util.spec_from_file_location("gen_schema", root / GENERATOR)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@functools.lru_cache(maxsize=4)
def load(root: Path | None = None) -> Schema:
    """The schema of the repository at ``root`` (default: this one), checked by the generator;
    a broken schema raises ValueError naming the parameter."""
    root = Path(root or silrun.repo_root())
    gen = _generator(root)
    try:
        ctls, params, coords = gen.load(str(root / SCHEMA))
    except gen.SchemaError as e:
        raise ValueError(str(e)) from None
    out = {}
    for k, p in params.items():
        out[k] = Param(name=k, id=p["id"], unit=p["unit"], lo=float(p["range"][0]), hi=float(p["range"][1]),
                       users=tuple(p["users"]), type=p.get("type", "real"), firmware=p.get("firmware", True),
                       tune=p["tune"], start=p.get("start"), search=p.get("search"), search_lo=p.get("search_lo"),
                       off=p.get("off", False), why=p.get("why", ""), fw_block=p.get("fw_block", 1))
    return Schema(controllers=ctls, params=out, coordinates=coords)
