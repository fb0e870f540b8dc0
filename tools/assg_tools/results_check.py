"""Do the generated files of results/ describe the committed files, and each other?
(issue 19, item 7; docs/results.md, "Where a result comes from")

    python -m assg_tools.results_check [--results results] [--params params] [--bin build/host/assg_sil]

Each check returns a list of problems (empty: it holds):

- :func:`check_tuning_record`: results/tuning.json (`make tune`) against params/ctl_*.ini:
  the values it says it wrote are the file's, its tuned keys are the schema's (count and
  names) and the file header's, its J is the header's, its date the header's, and the gain
  margin GM0 it quotes for ASSG is the one tools/assg_tools/linear.py computes from the file
  on the record's tuning plants;
- :func:`check_table4`: results/table4.md (`make sil`) quotes table4.csv's RMSE, names the
  committed parameter files, records its run (provenance line: the hash of its inputs, which
  must be today's inputs), and its tuning section says of each controller what
  sil_report.read_tuning says of tuning.json and the file; with a runner, the float sine run of
  every committed file gives table4.csv's RMSE again;
- :func:`check_params_source`: each committed params/ctl_*.ini is the study's nominal file of the
  lowest J (what docs/results.md says of them);
- :func:`check_study`: the study's files (`make study`) against each other: the J of each tuned
  file's header, study_tuning.json, study_tuning.csv and study.md; study.csv evaluates exactly
  those files in both builds, study_bounds.csv has ASSG's rows of study.csv; its manifest gives
  every file's sha256 and the run id that study.md and each tuned file quote.

A generated file known to be stale is listed in results/stale.json with the reason; for those
the test (tests/python/test_results_consistency.py) asserts that the check does fail, so a mark
cannot outlive the problem it names.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import re
import sys
from pathlib import Path
from typing import Sequence

from . import linear, provenance, silrun, tune

STALE = "stale.json"
GM_TOL_DB = 0.01
J_REL = 1e-5


def _rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def header_j_mm(text: str) -> float | None:
    m = re.search(r"^; tune: J = ([0-9.eE+-]+) mm", text, re.M)
    return float(m.group(1)) if m else None


def header_tuned_keys(text: str) -> list[str] | None:
    """The "; tune: tuned keys: ..." list of a tuned file's header (wrapped over lines)."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("; tune: tuned keys:"):
            keys = line.split(":", 2)[2].split()
            for more in lines[i + 1:]:
                words = more[len("; tune:"):].split() if more.startswith("; tune:") else []
                if not words or not all(re.fullmatch(r"[a-z_0-9]+\.[a-z_0-9]+", w) for w in words):
                    break
                keys += words
            return keys
    return None


def header_gm0_db(text: str) -> float | None:
    m = re.search(r"GM0 = (-?inf|[0-9.+-]+) dB", " ".join(x[len("; tune:"):].strip() for x in text.splitlines()
                                                       if x.startswith("; tune:")))
    return None if m is None else float(m.group(1))


def gm0_of_file(params_file: Path, plant_file: Path, plants: Sequence[dict], delay_s: float = 1e-3) -> float:
    """GM0 of the file's ASSG gains (tools/assg_tools/linear.py: the linearised ASPID, its SMC part
    included) on each of the plants (overrides of the plant file), the worst; -inf if unstable."""
    ctrl = linear.ctrl_from_params(tune.read_ini_flat(params_file), with_smc=True)
    worst = math.inf
    for p in plants:
        over = {k: repr(float(v)) for k, v in (p.get("overrides") or {}).items()}
        lin = linear.plant_from_ini(plant_file, delay_s=delay_s, overrides=over)
        worst = min(worst, linear.loop_gain_margin_db(lin, ctrl))
    return worst


def _same_db(a: float, b: float) -> bool:
    return (a == b) or (math.isfinite(a) and math.isfinite(b) and abs(a - b) <= GM_TOL_DB)


def check_tuning_record(tuning_json: Path, params_dir: Path, root: Path | None = None) -> list[str]:
    root = Path(root or silrun.repo_root())
    plant_file = root / tune.DEFAULT_PLANT
    try:
        rec = json.loads(tuning_json.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return [f"{tuning_json}: {exc}"]
    out = []
    for c, t in (rec.get("controllers") or {}).items():
        pf = params_dir / f"ctl_{c}.ini"
        where = f"{tuning_json.name} [{c}] / {pf.name}"
        try:
            text = pf.read_text(encoding="utf-8")
            have = tune.read_ini_flat(pf)
        except (OSError, ValueError) as exc:
            out.append(f"{where}: {exc}")
            continue
        diff = sorted(k for k, v in (t.get("written") or {}).items() if have.get(k) != float(v))
        if diff:
            out.append(f"{where}: the record's written values are not the file's ({', '.join(diff[:4])}"
                       f"{', ...' if len(diff) > 4 else ''})")
        schema_keys = [d.key for d in tune.SPACES.get(c, ())]
        tuned = list(t.get("tuned") or {})
        if tuned != schema_keys:
            out.append(f"{where}: the record tuned {len(tuned)} parameters, the schema's {c} has {len(schema_keys)}"
                       f" ({', '.join(sorted(set(schema_keys) ^ set(tuned))[:4])} differ)")
        hk = header_tuned_keys(text)  # the keys the tuner wrote (the winning candidate's)
        if hk is not None and set(hk) != set(t.get("written") or {}):
            out.append(f"{where}: the record wrote {len(t.get('written') or {})} keys, the file's header names "
                       f"{len(hk)}")
        hj, j = header_j_mm(text), t.get("J_written_file_m", t.get("J_tuned_m"))
        if hj is None or j is None or not math.isclose(hj, j * 1e3, rel_tol=J_REL):
            out.append(f"{where}: J {j and j * 1e3} mm in the record, {hj} mm in the file's header")
        m = re.search(r"^; tune: written by the tuner .* on (\d{4}-\d\d-\d\d \d\d:\d\d UTC)\s*$", text, re.M)
        if t.get("written_at") and (not m or m.group(1) != t["written_at"]):
            out.append(f"{where}: written on {t['written_at']} says the record, on {m and m.group(1)} the file")
        if c == "assg" and "gain_margin_db" in t:
            plants = (t.get("objective") or {}).get("plants") or [{"overrides": {}}]
            gm = gm0_of_file(pf, plant_file, plants)
            quoted = float(t["gain_margin_db"])
            if not _same_db(gm, quoted):
                out.append(f"{where}: GM0 {quoted:.2f} dB in the record, {gm:.2f} dB computed from the file "
                           "(tools/assg_tools/linear.py)")
            hg = header_gm0_db(text)
            if hg is not None and not _same_db(gm, hg):
                out.append(f"{pf.name}: GM0 {hg:.2f} dB in the header, {gm:.2f} dB computed from the file")
        if not t.get("run_id") or not t.get("inputs_sha256"):
            out.append(f"{where}: no provenance record (run_id, inputs_sha256)")
    return out


def table4_inputs_hash(root: Path, params_dir: Path) -> str:
    """The data `make sil` runs on: the committed parameter files, the evaluation scenarios and
    the plant file (the code is recorded apart: :func:`code_hash`; whether today's code gives the
    same numbers is checked by running it)."""
    from . import sil_report

    files = {f"params/ctl_{c}.ini": params_dir / f"ctl_{c}.ini" for c in sil_report.CONTROLLERS}
    files.update({v: root / v for v in sil_report.EVAL_SCENARIOS.values()})
    files["plant"] = root / tune.DEFAULT_PLANT
    return provenance.inputs_hash(files)


def code_hash(root: Path, binary: Path) -> str:
    """The code of a run on this machine (the runners' binaries and the tools): recorded, not
    compared (another compiler builds other bytes)."""
    return provenance.inputs_hash(provenance.code_files(root, binary))


def check_table4(results: Path, params_dir: Path, root: Path | None = None, binary: Path | None = None) -> list[str]:
    from . import sil_report

    root = Path(root or silrun.repo_root())
    out = []
    try:
        md = (results / "table4.md").read_text(encoding="utf-8")
        rows = _rows(results / "table4.csv")
    except OSError as exc:
        return [str(exc)]
    idx = {(r["trajectory"], r["controller"], r["build"]): float(r["rmse_m"]) for r in rows}
    # Table 4 (the paper's four, a section per trajectory) and Table 4b (the baselines of issue 20,
    # a ### subsection per trajectory)
    t4b = md.split("\n## Table 4b", 1)
    t4b = t4b[1].split("\n## ", 1)[0] if len(t4b) == 2 else ""
    for t in sil_report.EVAL_SCENARIOS:
        sec = md.split(f"\n## {t}\n", 1)
        if len(sec) != 2:
            out.append(f"table4.md: no section {t}")
            continue
        body = sec[1].split("\n## ", 1)[0]
        sub = t4b.split(f"\n### {t}\n", 1)
        body_b = sub[1].split("\n### ", 1)[0] if len(sub) == 2 else ""
        for c in sil_report.CONTROLLERS:
            where = body if c in silrun.PAPER_CONTROLLERS else body_b
            m = re.search(rf"^\| {re.escape(sil_report.LABEL[c])} \| ([0-9.]+) \| ([0-9.]+) \|", where, re.M)
            for k, b in enumerate(("float", "fixed")):
                want = idx.get((t, c, b))
                if m is None or want is None or m.group(k + 1) != f"{want * 1e3:.3f}":
                    out.append(f"table4.md: {t} {c} {b}: RMSE {m and m.group(k + 1)} mm, table4.csv {want}")
        for c in sil_report.CONTROLLERS:
            if f"`{(params_dir / f'ctl_{c}.ini').relative_to(root)}`" not in md:
                out.append(f"table4.md does not name params/ctl_{c}.ini")
    # the tuning section tells of each controller what read_tuning says of tuning.json and the file
    tj = results / "tuning.json"
    tuning = sil_report.read_tuning(tj, params_dir) or {}
    sec = md.split("\n## Tuning", 1)
    rows_t = sec[1].split("\n## ", 1)[0] if len(sec) == 2 else ""
    for c in sil_report.CONTROLLERS:
        m = re.search(rf"^\| {re.escape(sil_report.LABEL[c])} \| ([^|]*)\|", rows_t, re.M)
        said = m.group(1).strip() if m else None
        t = tuning.get(c)
        if t is None:
            want_other = None
        else:
            want_other = bool(t.get("not_this_file"))
        if said is None and t is not None:
            out.append(f"table4.md: no tuning row for {c}")
        elif said is not None and want_other is not None and said.startswith("another file") != want_other:
            out.append(f"table4.md: the tuning row of {c} ({said[:40]}) disagrees with tuning.json and "
                       f"ctl_{c}.ini ({t.get('not_this_file') or 'the record describes the file'})")
    m = re.search(r"^Provenance: run (\S+), inputs sha256 ([0-9a-f]{64})", md, re.M)
    if m is None:
        out.append("table4.md: no provenance line (run id, inputs sha256)")
    elif m.group(2) != table4_inputs_hash(root, params_dir):
        out.append("table4.md: its inputs hash is not that of today's parameter files, scenarios and plant: "
                   "`make sil` ran on other files")
    if binary is not None:
        jobs = [silrun.SilJob(scenario=root / sil_report.EVAL_SCENARIOS[t], controller=c, fixed=False,
                              params=params_dir / f"ctl_{c}.ini", tag=(t, c))
                for t in sil_report.EVAL_SCENARIOS for c in sil_report.CONTROLLERS]
        for job, r in zip(jobs, silrun.run_many(binary, jobs, workers=2, root=root, raise_errors=False)):
            t, c = job.tag
            want = idx.get((t, c, "float"))
            got = r.get("rmse_m") if isinstance(r, dict) else None
            if got is None or want is None or not math.isclose(got, want, rel_tol=1e-6):
                out.append(f"table4.csv: {t} {c} float RMSE {want}, the committed ctl_{c}.ini gives {got}")
    return out


def check_study(out_dir: Path) -> list[str]:
    """The study's files of one run against each other (module doc)."""
    from . import study

    problems = []
    try:
        js = json.loads((out_dir / "study_tuning.json").read_text(encoding="utf-8"))
        trows = _rows(out_dir / "study_tuning.csv")
        srows = _rows(out_dir / "study.csv")
        brows = _rows(out_dir / "study_bounds.csv")
        md = (out_dir / "study.md").read_text(encoding="utf-8")
    except (OSError, ValueError) as exc:
        return [str(exc)]
    csv_j = {f"{r['condition']}/{r['controller']}/seed{r['seed']}": float(r["J"]) for r in trows}
    if set(csv_j) != set(js):
        problems.append(f"study_tuning.csv and study_tuning.json list other cells "
                        f"({sorted(set(csv_j) ^ set(js))[:3]})")
    man = None
    try:
        man = json.loads((out_dir / study.MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        problems.append(f"{study.MANIFEST}: missing or unreadable: no provenance record of this study's run")
    for key, v in js.items():
        cond, c, seed = key.split("/")
        pf = out_dir / "params" / cond / seed / f"ctl_{c}.ini"
        try:
            text = pf.read_text(encoding="utf-8")
        except OSError:
            problems.append(f"{key}: no tuned file {pf.relative_to(out_dir)}")
            continue
        if key in csv_j and csv_j[key] != v["J_tuned_m"]:
            problems.append(f"{key}: J {v['J_tuned_m']} in study_tuning.json, {csv_j[key]} in study_tuning.csv")
        hj = header_j_mm(text)
        if hj is None or not math.isclose(hj, v["J_tuned_m"] * 1e3, rel_tol=J_REL):
            problems.append(f"{key}: J {v['J_tuned_m'] * 1e3} mm in study_tuning.json, {hj} mm in the file's header")
        if f"{v['J_tuned_m'] * 1e3:.4f}" not in md:
            problems.append(f"{key}: study.md does not quote its J {v['J_tuned_m'] * 1e3:.4f} mm")
        flat = tune.read_ini_flat(pf)
        diff = [k for k, x in (v.get("written") or {}).items() if not math.isclose(flat.get(k, math.nan), x,
                                                                                   rel_tol=1e-6)]
        if diff:
            problems.append(f"{key}: the written values are not the file's ({', '.join(diff[:3])})")
        if man is not None and f"; study: run {man['run_id']}," not in text:
            problems.append(f"{key}: the file does not quote the run {man['run_id']}")
    n = {}
    for r in srows:
        k = f"{r['condition']}/{r['controller']}/seed{r['seed']}"
        n.setdefault(k, set()).add((r["trajectory"], r["build"]))
    if set(n) != set(js):
        problems.append(f"study.csv evaluates other files than the study tuned ({sorted(set(n) ^ set(js))[:3]})")
    if any(len(x) != 2 * len(silrun.BUILDS) for x in n.values()):
        problems.append("study.csv: a file is not evaluated on both trajectories in both builds")
    assg = sorted((r["condition"], r["trajectory"], r["build"], r["seed"]) for r in srows if r["controller"] == "assg")
    if sorted((r["condition"], r["trajectory"], r["build"], r["seed"]) for r in brows) != assg:
        problems.append("study_bounds.csv: its rows are not ASSG's rows of study.csv")
    if man is not None:
        if provenance.stamp(man["run_id"], man["inputs_sha256"]) not in md:
            problems.append(f"study.md does not quote the manifest's run {man['run_id']}")
        for f, sha in man.get("files", {}).items():
            p = out_dir / f
            if not p.is_file() or provenance.file_sha256(p) != sha:
                problems.append(f"{f}: not the file the run {man['run_id']} wrote (sha256)")
    return problems


def check_params_source(results: Path, params_dir: Path) -> list[str]:
    """docs/results.md: "the committed params/ctl_*.ini are the study's nominal tuning (for each
    controller the seed with the lowest J)": each file's values are those of that seed's tuned file
    (any of the seeds that tie at the lowest J)."""
    try:
        js = json.loads((results / "study_tuning.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return [str(exc)]
    out = []
    for pf in sorted(params_dir.glob("ctl_*.ini")):
        c = pf.stem[len("ctl_"):]
        ks = [k for k in js if k.startswith(f"nominal/{c}/")]
        if not ks:
            out.append(f"{pf.name}: the study has no nominal tuning of {c}")
            continue
        jmin = min(js[k]["J_tuned_m"] for k in ks)
        have = tune.read_ini_flat(pf)
        best = [k for k in ks if js[k]["J_tuned_m"] == jmin]
        if not any(tune.read_ini_flat(results / "params" / "nominal" / k.split("/")[2] / pf.name) == have
                   for k in best):
            out.append(f"{pf.name}: not the study's nominal file of the lowest J ({', '.join(best)})")
    return out


def stale_marks(results: Path) -> dict[str, str]:
    try:
        return json.loads((results / STALE).read_text(encoding="utf-8"))
    except OSError:
        return {}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="assg-results-check", description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", default="results")
    ap.add_argument("--params", default="params")
    ap.add_argument("--bin", default=None, help="the float runner: also re-run the committed files (table 4)")
    args = ap.parse_args(argv)
    root = silrun.repo_root()
    res = Path(args.results).resolve()
    par = Path(args.params).resolve()
    binary = Path(args.bin).resolve() if args.bin else None
    marks = stale_marks(res)
    bad = 0
    for name, problems in (("tuning.json", check_tuning_record(res / "tuning.json", par, root)),
                           ("table4", check_table4(res, par, root, binary)),
                           ("study", check_study(res)),
                           ("params", check_params_source(res, par))):
        state = "stale (marked)" if name in marks else ("agrees" if not problems else "DISAGREES")
        print(f"{name}: {state}")
        for p in problems:
            print(f"  - {p}")
        bad += bool(problems) and name not in marks
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
