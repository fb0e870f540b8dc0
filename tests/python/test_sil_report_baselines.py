"""make sil's second Table 4 (issue 20, item 7): the paper's four stay alone in the paper's
table; the baselines get their own table with the same metrics, their RMSE ratios and the
verdict on issue 20's goal (PID_FF <= 0.5 x PID), computed from the runs (pure rendering)."""
import re

from assg_tools import sil_report, silrun

RMSE = {"pid": 0.40e-3, "fpid": 0.38e-3, "smcpid": 0.39e-3, "assg": 0.41e-3,
        "pid_ff": 0.18e-3, "assg_ff": 0.19e-3, "adrc": 1.2e-3, "smithpid": 0.40e-3}


def rows(rmse):
    out = []
    for t in ("sinusoid", "trapezoid"):
        for c, v in rmse.items():
            for b in ("float", "fixed"):
                out.append(dict(trajectory=t, controller=c, build=b, rmse_m=v * (1.001 if b == "fixed" else 1.0),
                                are_pct=0.1, max_abs_err_m=3 * v, energy_j=100.0, saturations=0, step_errors=0,
                                du_rms_rpm=1.0, u_hf_rms_rpm=2.0))
    return out


def section(md, start, end):
    a = md.index(start)
    b = md.index(end, a + len(start))
    return md[a:b]


def test_the_paper_table_keeps_the_four_and_the_second_table_has_the_baselines():
    md = sil_report.render_markdown(rows(RMSE))
    paper = section(md, "## sinusoid", "## trapezoid")
    second = section(md, "## Table 4b", "## Summary")
    for c in silrun.PAPER_CONTROLLERS:
        assert f"| {sil_report.LABEL[c]} |" in paper
    for c in silrun.NEW_CONTROLLERS:
        assert f"| {sil_report.LABEL[c]} |" not in paper
        assert len(re.findall(rf"^\| {sil_report.LABEL[c]} \| ", second, re.M)) == 2, c  # one row per trajectory
    # the same metrics: RMSE 0.180 mm float, 0.180 fixed; ratio PID_FF / PID = 0.45 in both builds
    assert "| PID_FF | 0.180 | 0.180 | 1.0010 |" in second
    assert "| PID_FF / PID | 0.450 | 0.450 |" in second
    assert "| ASSG_FF / PID_FF | 1.056 | 1.056 |" in second
    summary = md[md.index("## Summary"):]
    assert summary.count("PID_FF / PID = 0.450: **met**") == 4
    assert summary.count("ASSG's mechanisms add nothing on top of the feedforward") == 4


def test_the_goal_verdict_follows_the_runs():
    md = sil_report.render_markdown(rows(dict(RMSE, pid_ff=0.21e-3, assg_ff=0.1e-3)))
    summary = md[md.index("## Summary"):]
    assert summary.count("PID_FF / PID = 0.525: **not met**") == 4
    assert "add nothing" not in summary


def test_without_baseline_runs_there_is_no_second_table():
    md = sil_report.render_markdown(rows({c: RMSE[c] for c in silrun.PAPER_CONTROLLERS}))
    assert "Table 4b" not in md and "Issue 20" not in md
