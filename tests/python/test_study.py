"""`pcsim study`: config expansion and errors, aggregation, and a shortened study end to end."""

import csv
import json
import math
import os
import subprocess
import sys

import pytest

from pcsim.config import ConfigError
from pcsim.study import load_study
from pcsim.study.evaluate import aggregate
from pcsim.study.report import CASE_COLUMNS, SUMMARY_COLUMNS

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BASE = os.path.join(ROOT, "examples", "oscillator_multispan.toml")
EXAMPLE = os.path.join(ROOT, "examples", "four_speeds.toml")

SHORT = f"""
[study]
base = {json.dumps(BASE)}
speeds_kmh = [80.0]
models = ["rigid", "rigid-flexible"]
seeds = [1, 2]
workers = 2

[study.model.rigid]
note = "test model"

[study.model.rigid-flexible.oscillator]
stiffness = [100.0, 4000.0]

[busbar]
n_spans = 3
probes = [15.0]

[evaluation]
exclude_start_spans = 1
exclude_end_spans = 1
"""


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def pcsim(*args):
    return subprocess.run([sys.executable, "-m", "pcsim", *args], capture_output=True,
                          text=True, timeout=300)


def test_cases_are_the_product_with_overrides(tmp_path):
    s = load_study(write(tmp_path, SHORT))
    assert [c.id for c in s.cases] == ["v80_rigid_s1", "v80_rigid_s2",
                                       "v80_rigid-flexible_s1", "v80_rigid-flexible_s2"]
    rf = s.cases[2].config
    assert rf["oscillator.stiffness"] == [100.0, 4000.0]      # nested table flattened
    assert s.cases[0].config["oscillator.stiffness"] == [100.0, 5000.0]  # from the base file
    assert rf["busbar.n_spans"] == 3                          # inline section wins
    assert rf["load.speed"] == pytest.approx(80 / 3.6)
    assert s.models["rigid"]["note"] == "test model"
    assert [c.id for c in s.select(models=["rigid"], seeds=[2])] == ["v80_rigid_s2"]
    with pytest.raises(ValueError, match="not in study.speeds_kmh"):
        s.select(speeds=[40.0])


def test_seed_key_goes_into_the_case_config(tmp_path):
    text = SHORT.replace("workers = 2", 'workers = 2\nseed_key = "busbar.window_lag_spans"')
    s = load_study(write(tmp_path, text))
    assert [c.config["busbar.window_lag_spans"] for c in s.cases[:2]] == [1, 2]


@pytest.mark.parametrize("edit, key, reason", [
    (("workers = 2", "workers = 2\nworkerz = 3"), "study.workerz", "unknown key"),
    (("seeds = [1, 2]", "seeds = [1, 1]"), "study.seeds", "repeated: 1"),
    (("seeds = [1, 2]", "seeds = [1.5]"), "study.seeds[0]", "expected an integer"),
    (("seeds = [1, 2]", "seeds = []"), "study.seeds", "at least 1"),
    (('[study.model.rigid]\nnote = "test model"', ""), "study.model.rigid", "missing"),
    (("stiffness = [100.0, 4000.0]", "stiffnes = [100.0, 4000.0]"),
     "study.model.rigid-flexible: oscillator.stiffnes", "unknown key"),
    (("n_spans = 3", "n_spans = 0"), "study.model.rigid: busbar.n_spans", "must be >= 1"),
    (('models = ["rigid", "rigid-flexible"]', 'models = ["rigid", "bad name"]'),
     "study.models[1]", "must be a name"),
    (("workers = 2", "workers = 2\nwindow_start_s = 0.2"), "study.window_start_s",
     "moved: the evaluation is the case config's [evaluation] section"),
    (("exclude_end_spans = 1", "exclude_end_spans = -1"),
     "study.model.rigid: evaluation.exclude_end_spans", "must be >= 0"),
])
def test_bad_study_configs_name_the_key(tmp_path, edit, key, reason):
    old, new = edit
    assert old in SHORT
    with pytest.raises(ConfigError) as info:
        load_study(write(tmp_path, SHORT.replace(old, new)))
    assert any(k == key and reason in r for k, r in info.value.errors), info.value.errors


def test_aggregate_mean_and_spread_by_hand(tmp_path):
    s = load_study(write(tmp_path, SHORT))
    rows = [{"id": c.id, "speed_kmh": c.speed_kmh, "model": c.model, "seed": c.seed,
             "status": "ok", "mean": 50.0 + c.seed, "std": 1.0} for c in s.cases]
    rows[3]["status"] = "failed"
    agg = aggregate(s, rows)
    assert [(a["model"], a["status"], a["n_ok"]) for a in agg] == [
        ("rigid", "ok", 2), ("rigid-flexible", "partial", 1)]
    assert agg[0]["mean"] == 51.5
    assert agg[0]["mean_spread"] == pytest.approx(math.sqrt(0.5))  # SD of 51, 52, ddof = 1
    assert agg[0]["std_spread"] == 0.0
    assert agg[1]["mean"] == 51.0 and math.isnan(agg[1]["mean_spread"])  # one seed
    assert agg[1]["not_ok"] == "s2:failed"


def read_csv(path):
    """Rows keyed by column name: the headers carry units ("mean [N]"), stripped here."""
    from pcsim.study.report import read_csv as read

    return read(path)


def test_short_study_end_to_end_through_the_cli(tmp_path):
    study = write(tmp_path, SHORT)
    out = tmp_path / "out"
    p = pcsim("study", str(study), "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "Mean N" in p.stdout and "rigid-flexible" in p.stdout

    rows = read_csv(out / "summary.csv")
    assert list(rows[0]) == SUMMARY_COLUMNS
    header = (out / "summary.csv").read_text().splitlines()[0].split(",")
    assert {"mean [N]", "std_spread [N]", "std_over_mean [1]", "loss_percent [%]",
            "loss_longest_s [s]", "mid_peak_amp [m/s^2]", "std_paired_ci95_low [N]",
            "std_paired_n_larger [1]", "speed_kmh [km/h]", "model"} <= set(header)
    assert [(r["speed_kmh"], r["model"], r["status"], r["n_ok"]) for r in rows] == [
        ("80.0", "rigid", "ok", "2"), ("80.0", "rigid-flexible", "ok", "2")]
    for r in rows:
        assert 40.0 < float(r["mean"]) < 80.0 and float(r["std"]) > 0
        assert float(r["stat_max"]) == pytest.approx(float(r["mean"]) + 3 * float(r["std"]))
        assert float(r["std_spread"]) == 0.0  # no seed key: the seeds are the same run
        assert float(r["loss_percent"]) >= 0.0
    cases = read_csv(out / "cases.csv")
    assert list(cases[0]) == CASE_COLUMNS and len(cases) == 4
    for c in cases:
        assert (out / c["results_file"]).exists()
        assert json.loads((out / "cases" / c["id"] / "summary.json").read_text())["status"] == "ok"
    for stem in ("contact_force_v80", "spectrum_v80", "mean_sd_vs_speed"):
        for ext in ("png", "svg"):
            assert (out / "plots" / f"{stem}.{ext}").stat().st_size > 1000
    report = (out / "report.md").read_text()
    for heading in ("## Contact force", "## Paired comparison, seed by seed", "## Acceptance",
                    "## Comparison with the paper", "### Reason for the differences",
                    "## Solver statistics and wall times", "## Configuration",
                    "plots/spectrum_v80.png"):
        assert heading in report, heading
    assert "No reason recorded yet" in report  # no discrepancy_note in this study file
    assert "58.69" in report  # the paper's 80 km/h rigid-flexible mean

    # One model again: its cases are done (resume), nothing runs, the tables cover all four.
    before = {c.name: (c / "results.nc").stat().st_mtime_ns for c in (out / "cases").iterdir()}
    p = pcsim("study", str(study), "--out", str(out), "--model", "rigid", "--quiet")
    assert p.returncode == 0, p.stderr
    info = json.loads((out / "study.json").read_text())
    assert info["n_run"] == 0 and info["n_done_before"] == 2
    assert sorted(info["selected"]) == ["v80_rigid_s1", "v80_rigid_s2"]
    assert {c.name: (c / "results.nc").stat().st_mtime_ns
            for c in (out / "cases").iterdir()} == before
    assert len(read_csv(out / "cases.csv")) == 4

    # Another study into the same --out is refused, nothing touched ...
    write(tmp_path, SHORT.replace("n_spans = 3", "n_spans = 4"))
    report_before = (out / "report.md").read_bytes()
    p = pcsim("study", str(study), "--out", str(out), "--quiet")
    assert p.returncode == 2 and "another study" in p.stderr and "--overwrite" in p.stderr
    assert (out / "report.md").read_bytes() == report_before
    # ... and re-evaluated as it is, its old cases are stale, not silently reused.
    p = pcsim("study", str(study), "--out", str(out), "--report-only", "--quiet")
    assert {c["status"] for c in read_csv(out / "cases.csv")} == {"stale"}


def test_failed_case_is_recorded_and_the_others_go_on(tmp_path):
    text = SHORT.replace("[study.model.rigid]\n", "[study.model.rigid]\n\"solver.max_steps\" = 5\n")
    out = tmp_path / "out"
    p = pcsim("study", str(write(tmp_path, text)), "--out", str(out), "--quiet", "--seed", "1")
    assert p.returncode == 1 and "v80_rigid_s1" in p.stderr
    cases = {c["id"]: c for c in read_csv(out / "cases.csv")}
    assert cases["v80_rigid_s1"]["status"] == "failed"
    assert "max_steps" in cases["v80_rigid_s1"]["message"]
    assert cases["v80_rigid-flexible_s1"]["status"] == "ok"
    assert cases["v80_rigid_s2"]["status"] == "missing"
    rows = {r["model"]: r for r in read_csv(out / "summary.csv")}
    assert rows["rigid"]["status"] == "failed" and rows["rigid"]["mean"] == ""
    assert rows["rigid-flexible"]["status"] == "partial"


def test_cli_usage_errors(tmp_path):
    study = write(tmp_path, SHORT)
    p = pcsim("study", str(study), "--out", str(tmp_path / "o"), "--speed", "40")
    assert p.returncode == 2 and "--speed 40" in p.stderr and "speeds_kmh" in p.stderr
    p = pcsim("study", str(study), "--out", str(tmp_path / "o"), "--set", "study.workers=0")
    assert p.returncode == 2 and "study.workers" in p.stderr


@pytest.mark.slow
def test_full_four_speed_study(tmp_path):
    out = tmp_path / "four_speeds"
    p = pcsim("study", EXAMPLE, "--out", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    rows = read_csv(out / "summary.csv")
    assert len(rows) == 8 and all(r["status"] == "ok" and r["n_ok"] == "5" for r in rows)
    report = (out / "report.md").read_text()
    assert report.count("the rigid-flexible σ minus the rigid σ is") == 4
    assert "Table 1 (pantograph parameters) is missing" in report  # discrepancy_note
    # the paper's finding 1: the mean contact force is the static one at every speed
    for r in rows:
        assert abs(float(r["mean"]) - 58.68) < 0.005 * 58.68, r
    for v in (20, 40, 60, 80):
        assert (out / "plots" / f"spectrum_v{v}.svg").exists()


def test_attribution_quadrature_by_hand(tmp_path):
    from pcsim.study.evaluate import attribution

    text = SHORT.replace('models = ["rigid", "rigid-flexible"]',
                         'models = ["rigid", "rigid-flexible", "smooth"]\n'
                         'attribution_paths = ["rigid-flexible", "smooth"]')
    text += '\n[study.model.smooth]\n"oscillator.damping" = [30.0, 30.0]\n'
    s = load_study(write(tmp_path, text))
    sds = {"rigid": 5.0, "rigid-flexible": 3.0, "smooth": 4.0}  # 3-4-5: the sum is the full
    rows = [{"speed_kmh": c.speed_kmh, "model": c.model, "seed": c.seed, "status": "ok",
             "std": sds[c.model] + (0.1 if c.seed == 2 else -0.1)} for c in s.cases]
    (a,) = attribution(s, rows)
    assert a["full"] == "rigid" and a["paths"] == pytest.approx({"rigid-flexible": 3.0,
                                                                 "smooth": 4.0})
    assert a["quadrature"] == pytest.approx(5.0) and a["ratio"] == pytest.approx(1.0)
    assert a["within_10_percent"] is True
    rows = [dict(r, std=2 * r["std"]) if r["model"] == "smooth" else r for r in rows]
    (a,) = attribution(s, rows)
    assert a["ratio"] == pytest.approx(math.sqrt(9 + 64) / 5) and not a["within_10_percent"]
    bad = text.replace('attribution_paths = ["rigid-flexible", "smooth"]',
                       'attribution_paths = ["rigid-flexible", "nope"]')
    with pytest.raises(ConfigError) as info:
        load_study(write(tmp_path, bad))
    assert any(k == "study.attribution_paths[1]" for k, _ in info.value.errors)


def test_attribution_rest_of_the_full_run_from_the_results(tmp_path):
    """Full = path + another part: the rest (full minus path, sample by sample) is that
    other part, uncorrelated with the path, and path and rest add in quadrature."""
    import numpy as np

    from pcsim.io import write_results
    from pcsim.study.evaluate import attribution

    text = SHORT.replace('models = ["rigid", "rigid-flexible"]',
                         'models = ["rigid", "rigid-flexible"]\n'
                         'attribution_paths = ["rigid-flexible"]')
    s = load_study(write(tmp_path, text))
    v = s.cases[0].config["load.speed"]
    t = np.arange(0, 1.3, 1e-3)
    x = 0.5 + v * t
    other = 3.0 * np.sin(2 * np.pi * 4.0 * t)            # only in the full run
    path = 2.0 * np.sin(2 * np.pi * 1.3 * t + 0.4)       # in both
    rows = []
    for c in s.cases:
        f = 60.0 + path + (other if c.model == "rigid" else 0.0)
        rel = os.path.join("cases", c.id, "results.nc")
        os.makedirs(tmp_path / "cases" / c.id)
        write_results(tmp_path / rel, t, {"contact_force": f, "contact_x": x},
                      {"contact_force": "N", "contact_x": "m"})
        rows.append({"id": c.id, "speed_kmh": c.speed_kmh, "model": c.model, "seed": c.seed,
                     "status": "ok", "std": 1.0, "results_file": rel})
    (a,) = attribution(s, rows, str(tmp_path))
    r = a["rest"]["rigid-flexible"]
    sec = (x >= 10.0) & (x <= 20.0)  # spans 2 of 3: the section of SHORT
    assert r["n"] == 2
    assert r["rest"] == pytest.approx(other[sec].std(), rel=1e-4)  # the 20 Hz filter: 3e-6
    expected_corr = np.corrcoef(other[sec], path[sec])[0, 1]
    assert r["corr"] == pytest.approx(expected_corr, abs=1e-3)
    full = (path + other)[sec]
    assert r["rest_ratio"] == pytest.approx(math.hypot(path[sec].std(), other[sec].std())
                                            / full.std(), rel=1e-3)
