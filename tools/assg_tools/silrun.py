"""Run the C SIL runner ``build/host/assg_sil`` and parse its JSON line.

The runner (host_sim/sil/sil_main.c) is called as::

    assg_sil --scenario FILE --controller pid|fpid|smcpid|assg [--params FILE]
             [--plant FILE] [--fixed] [--csv OUT] [--set section.key=value ...]

and prints one JSON line with ``scenario, controller, build, rmse_m, are_pct,
max_abs_err_m, energy_j, saturations, steps, step_errors, duration_s,
u_hf_rms_rpm, u_tv_rpm_per_s, hf_corner_hz`` (required here), then
``sensor_delay_steps, actuator_delay_steps, drifting_params`` and the seconds each
ASSG gain sat at its eq. 21 bounds, ``kp_at_min_s`` ... ``kd_at_max_s`` (null for the
other controllers; OPTIONAL_FIELDS).  A
non-zero exit raises :class:`SilError` with the runner's stderr.

The runner resolves its default ``params/ctl_<controller>.ini`` and
``params/eha_default.ini`` relative to its working directory, so every run
is started in the repository root (``root``) and every path given here is made
absolute first.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

#: Fields of the runner's JSON line, in its order (sil_main.c).
JSON_FIELDS = (
    "scenario",
    "controller",
    "build",
    "rmse_m",
    "are_pct",
    "max_abs_err_m",
    "energy_j",
    "saturations",
    "steps",
    "step_errors",
    "duration_s",
    "u_hf_rms_rpm",
    "u_tv_rpm_per_s",
    "hf_corner_hz",
)

#: Fields the runner prints after those (docs/sil.md, "The runner").
OPTIONAL_FIELDS = (
    "sensor_delay_steps",
    "actuator_delay_steps",
    "drifting_params",
    "kp_at_min_s",
    "kp_at_max_s",
    "ki_at_min_s",
    "ki_at_max_s",
    "kd_at_min_s",
    "kd_at_max_s",
)

#: the paper's four controllers (its Table 4) and issue 20's baselines; CONTROLLERS, every
#: controller of the runner, is params/schema.toml's order (tests/python/test_param_schema.py)
PAPER_CONTROLLERS = ("pid", "fpid", "smcpid", "assg")
NEW_CONTROLLERS = ("pid_ff", "assg_ff", "adrc", "smithpid")
CONTROLLERS = PAPER_CONTROLLERS + NEW_CONTROLLERS
BUILDS = ("float", "fixed")


class SilError(RuntimeError):
    """The runner failed (non-zero exit, no or bad JSON line, timeout)."""

    def __init__(self, message: str, cmd: Sequence[str] = (), returncode: int | None = None, stderr: str = ""):
        self.cmd = list(cmd)
        self.returncode = returncode
        self.stderr = stderr
        self.message = message
        text = message
        if stderr.strip():
            text += "\n--- runner stderr ---\n" + stderr.strip()
        if cmd:
            text += "\n--- command ---\n" + " ".join(_quote(c) for c in cmd)
        super().__init__(text)


    @property
    def reason(self) -> str:
        """Why the run failed, in one line: the runner's first line on stderr (its error
        message), else the message of this error."""
        for line in self.stderr.splitlines():
            if line.strip():
                return line.strip()
        return self.message.splitlines()[0] if self.message else "failed"


def _quote(s: str) -> str:
    return s if s and all(c.isalnum() or c in "-_./=:+," for c in s) else repr(s)


def repo_root() -> Path:
    """The repository root: tools/assg_tools/silrun.py -> ../.."""
    return Path(__file__).resolve().parents[2]


def format_value(x: float | int | str) -> str:
    """A number as the runner's ``--set`` and the INI files want it: exact, short."""
    if isinstance(x, str):
        return x
    if isinstance(x, bool):
        return str(int(x))
    if isinstance(x, int):
        return str(x)
    return repr(float(x)) if x != int(x) or abs(x) >= 1e15 else str(int(x))


def format_set(key: str, value: float | int | str) -> str:
    """``section.key=value`` for ``--set``."""
    if "." not in key:
        raise ValueError(f"parameter key '{key}' must be section.key")
    return f"{key}={format_value(value)}"


@dataclass(frozen=True)
class SilJob:
    """One run of the runner."""

    scenario: str | os.PathLike
    controller: str
    fixed: bool = False
    params: str | os.PathLike | None = None
    plant: str | os.PathLike | None = None
    csv: str | os.PathLike | None = None
    sets: Mapping[str, float | int | str] | Sequence[str] = field(default_factory=dict)
    tag: object = None  # free use by the caller (e.g. an index)
    abort_above_m: float | None = None  # --abort-above: stop once the RMSE is sure to exceed it


def build_command(
    binary: str | os.PathLike,
    scenario: str | os.PathLike,
    controller: str,
    *,
    fixed: bool = False,
    params: str | os.PathLike | None = None,
    plant: str | os.PathLike | None = None,
    csv: str | os.PathLike | None = None,
    sets: Mapping[str, float | int | str] | Sequence[str] = (),
    root: str | os.PathLike | None = None,
    abort_above_m: float | None = None,
) -> list[str]:
    """The runner's argument vector; relative paths are taken relative to ``root``."""
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller '{controller}' (one of {', '.join(CONTROLLERS)})")
    base = Path(root) if root is not None else Path.cwd()

    def ab(p: str | os.PathLike) -> str:
        q = Path(p)
        return str(q if q.is_absolute() else (base / q).resolve())

    cmd = [ab(binary), "--scenario", ab(scenario), "--controller", controller]
    if params is not None:
        cmd += ["--params", ab(params)]
    if plant is not None:
        cmd += ["--plant", ab(plant)]
    if fixed:
        cmd.append("--fixed")
    if csv is not None:
        cmd += ["--csv", ab(csv)]
    if isinstance(sets, Mapping):
        items = [format_set(k, v) for k, v in sets.items()]
    else:
        items = list(sets)
    if len(items) > 64:
        raise ValueError(f"{len(items)} --set options: the runner takes at most 64")
    for s in items:
        cmd += ["--set", s]
    if abort_above_m is not None:
        cmd += ["--abort-above", f"{float(abort_above_m):.9g}"]
    return cmd


def parse_json_line(stdout: str) -> dict:
    """The last line of stdout that parses as a JSON object with the runner's fields."""
    for line in reversed(stdout.strip().splitlines()):
        line = line.strip()
        if not line.startswith("{"):
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"the runner's JSON line does not parse: {exc}: {line!r}") from None
        missing = [k for k in JSON_FIELDS if k not in obj]
        if missing:
            raise ValueError(f"the runner's JSON line lacks {', '.join(missing)}: {line!r}")
        return obj
    raise ValueError("the runner printed no JSON line")


def run(
    binary: str | os.PathLike,
    scenario: str | os.PathLike,
    controller: str,
    *,
    fixed: bool = False,
    params: str | os.PathLike | None = None,
    plant: str | os.PathLike | None = None,
    csv: str | os.PathLike | None = None,
    sets: Mapping[str, float | int | str] | Sequence[str] = (),
    root: str | os.PathLike | None = None,
    timeout: float = 300.0,
    abort_above_m: float | None = None,
) -> dict:
    """Run the runner once; its JSON result plus ``wall_s`` (and ``csv`` if asked)."""
    root = Path(root) if root is not None else repo_root()
    cmd = build_command(
        binary, scenario, controller, fixed=fixed, params=params, plant=plant, csv=csv, sets=sets, root=root,
        abort_above_m=abort_above_m,
    )
    if not Path(cmd[0]).is_file():
        raise SilError(f"the SIL runner {cmd[0]} does not exist (build it with `make sil-bin`)", cmd)
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired as exc:
        raise SilError(f"the SIL runner timed out after {timeout:g} s", cmd, None, str(exc.stderr or "")) from None
    except OSError as exc:
        raise SilError(f"cannot start the SIL runner: {exc}", cmd) from None
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SilError(
            f"the SIL runner exited with status {proc.returncode} "
            f"({controller}, {Path(scenario).name}{', fixed' if fixed else ''})",
            cmd,
            proc.returncode,
            proc.stderr,
        )
    try:
        res = parse_json_line(proc.stdout)
    except ValueError as exc:
        raise SilError(str(exc), cmd, proc.returncode, proc.stderr) from None
    res["wall_s"] = wall
    if csv is not None:
        res["csv"] = str(csv)
    if proc.stderr.strip():
        res["stderr"] = proc.stderr.strip()
    return res


def run_job(binary: str | os.PathLike, job: SilJob, root: str | os.PathLike | None = None, timeout: float = 300.0) -> dict:
    return run(
        binary,
        job.scenario,
        job.controller,
        fixed=job.fixed,
        params=job.params,
        plant=job.plant,
        csv=job.csv,
        sets=job.sets,
        root=root,
        timeout=timeout,
        abort_above_m=job.abort_above_m,
    )


def default_workers() -> int:
    """Two worker processes (the target machine has 2 cores), fewer if the CPU has fewer."""
    return max(1, min(2, os.cpu_count() or 1))


def run_many(
    binary: str | os.PathLike,
    jobs: Iterable[SilJob],
    *,
    workers: int | None = None,
    root: str | os.PathLike | None = None,
    timeout: float = 300.0,
    on_done: Callable[[int, SilJob, dict | None, Exception | None], None] | None = None,
    raise_errors: bool = True,
) -> list[dict | SilError]:
    """Run jobs over ``workers`` runner processes at once (threads each waiting on one
    subprocess).  Results come back in the order of ``jobs``; ``on_done(i, job, result,
    error)`` is called as each one finishes.  With ``raise_errors`` the first failure
    is raised after every job has finished; otherwise the SilError is put in its place.
    """
    jobs = list(jobs)
    out: list[dict | SilError | None] = [None] * len(jobs)
    first_error: SilError | None = None
    with ThreadPoolExecutor(max_workers=workers or default_workers()) as pool:
        futs = {pool.submit(run_job, binary, j, root, timeout): i for i, j in enumerate(jobs)}
        for fut in as_completed(futs):
            i = futs[fut]
            try:
                res = fut.result()
                err = None
            except SilError as exc:
                res, err = None, exc
            out[i] = res if err is None else err
            if err is not None and first_error is None:
                first_error = err
            if on_done is not None:
                on_done(i, jobs[i], res, err)
    if raise_errors and first_error is not None:
        raise first_error
    return out  # type: ignore[return-value]
