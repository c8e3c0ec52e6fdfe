"""The four-speed study on the coupled car + pantograph + busbar model, shortened: one speed
(80 km/h), a 60 m section, two irregularity seeds, both pantograph models, through the CLI.
Checks what the issue asks of the results: the mean contact force equals the static one
(58.68 N) within 0.5 %, different seeds give different runs (a real spread), the
speed-independent head-acceleration peak is found near the calibrated head mode, and the report
carries the comparison with the paper and the reason for the differences."""

from pcsim.study.report import read_csv
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BASE = os.path.join(ROOT, "examples", "chongqing_line3.toml")
STUDY = os.path.join(ROOT, "examples", "four_speeds.toml")


def test_short_coupled_study(tmp_path):
    text = open(STUDY).read().replace('base = "chongqing_line3.toml"', f"base = {json.dumps(BASE)}")
    text = text.replace("seeds = [1, 2, 3, 4, 5]", "seeds = [1, 2]")
    text = text.replace("speeds_kmh = [20.0, 40.0, 60.0, 80.0]", "speeds_kmh = [80.0]")
    text += "\n[busbar]\nn_spans = 6\nspan_length = 10.0\nelements_per_span = 20\n"
    study = tmp_path / "study.toml"
    study.write_text(text)
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "pcsim", "study", str(study), "--out", str(out),
                        "--quiet"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    with open(out / "summary.csv", newline="") as fh:
        rows = {r["model"]: r for r in read_csv(fh.name)}
    assert set(rows) == {"rigid", "rigid-flexible"}
    for r in rows.values():
        assert r["status"] == "ok" and r["n_ok"] == "2"
        assert abs(float(r["mean"]) - 58.68) < 0.005 * 58.68, r
        assert float(r["std"]) > 0.1 and float(r["std_spread"]) > 0  # seeds matter
        assert 7.0 < float(r["mid_peak_hz"]) < 12.0, r
    report = (out / "report.md").read_text()
    assert "## Comparison with the paper" in report
    assert "Table 1 (pantograph parameters) is missing" in report
    with open(out / "cases.csv", newline="") as fh:
        cases = list(read_csv(fh.name))
    summaries = [json.loads((out / "cases" / c["id"] / "summary.json").read_text()) for c in cases]
    for s in summaries:
        assert abs(s["solver_stats"]["static_contact_force"] - 58.68) < 0.01
