"""Every committed study file through the acceptance gate of its condition (docs/notes/tuning_cost.md,
"The gate's limits"): the largest ratio of each test to the file's own tuning runs.

    nice -n 10 .venv/bin/python scripts/gate_calibration.py
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from assg_tools import silrun, study, tune  # noqa: E402

root = silrun.repo_root()
binary = root / "build/host/assg_sil"
out = root / "build/meas/gatecal"
cfg = study.Config()
for cond in study.CONDITIONS:
    tunes, _ = study.condition_files(root, out, cond, cfg)
    gsc = study.gate_files(root, out, cond)
    for c in tune.TUNE_ORDER:
        gate = study.gate_for(binary, root, c, cond, gsc, root / tune.DEFAULT_PLANT, out / "scenarios" / cond / "derived")
        for seed in (1, 2, 3):
            pf = root / "results/params" / cond / f"seed{seed}" / f"ctl_{c}.ini"
            obj = tune.Objective(binary, c, pf, root, scenarios=[str(p) for p in tunes],
                                 plants=study.tuning_plants(cond, root / tune.DEFAULT_PLANT), derived_dir=out / "derived")
            j, own = obj.evaluate_file(pf, workers=1)
            v = gate.check({}, pf, own)
            base = [r for r in own if "cost_m" in r]
            hfo = max(r["u_hf_rms_rpm"] for r in base)
            rmo = max(r["rmse_m"] for r in base)
            rr = max((r.get("rmse_m", 99) / rmo, r["run"]) for r in v["runs"])
            hr = max((r.get("u_hf_rms_rpm", 1e9), r["run"]) for r in v["runs"])
            hp = max((r.get("hold_peak_m", 0) / rmo, r["run"]) for r in v["runs"])
            print(f"{cond:10s} {c:6s} s{seed} J {j * 1e3:.4f} pass={v['passed']!s:5s} rmse_ratio {rr[0]:6.2f} {rr[1]:28s} "
                  f"hf {hr[0]:7.2f} (own {hfo:5.2f}) {hr[1]:28s} hold_peak/rmse {hp[0]:7.3f} {len(v['runs'])} runs; "
                  + "; ".join(v["reasons"][:2]), flush=True)
