"""The one evaluation (issue 13): the busbar section by position, the field's indices on
signals with known answers, the acceptance table, the paired comparison, and `pcsim run`'s
summary.json against the study's table."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from pcsim.config import ConfigError, load_config_dict
from pcsim.metrics import (acceptance, collection_quality, evaluation_section,
                           paired_difference)
from pcsim.metrics.evaluation import evaluate_run, support_positions

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OSC = os.path.join(ROOT, "examples", "oscillator_multispan.toml")


def uniform(t_end, dt):
    n = int(round(t_end / dt))
    return np.arange(n + 1) * dt


# -- the section -------------------------------------------------------------------------

def test_section_is_whole_spans_with_the_end_spans_left_out():
    s = np.arange(11) * 10.0
    sec = evaluation_section(s, 2, 1)
    assert (sec.first_span, sec.last_span, sec.x_start, sec.x_end) == (2, 8, 20.0, 90.0)
    assert sec.complete
    # a record that starts at 25 m and stops at 71 m covers spans 3..6 whole only
    sec = evaluation_section(s, 2, 1, covered=(25.0, 71.0))
    assert (sec.first_span, sec.last_span, sec.complete) == (3, 6, False)
    with pytest.raises(ValueError, match="exclude_start_spans"):
        evaluation_section(s, 6, 4)
    with pytest.raises(ValueError, match="no whole span"):
        evaluation_section(s, 0, 0, covered=(11.0, 19.0))


# -- indices on signals with known answers --------------------------------------------------

@pytest.mark.independent
def test_mean_and_sigma_of_a_sine_over_whole_periods():
    # 10 m spans at 10 m/s, two periods of 0.5 s per span; 3 spans evaluated of 5
    dt, v, f0, A = 1e-3, 10.0, 2.0, 7.0
    t = uniform(5.0, dt)
    x = v * t
    f = 60.0 + A * np.sin(2 * np.pi * f0 * t)
    q = collection_quality(t, f, x, np.arange(6) * 10.0, exclude_start=1, exclude_end=1)
    assert q["section"]["x_start_m"] == 10.0 and q["section"]["x_end_m"] == 40.0
    n = q["n_samples"] - 1  # samples per whole number of periods; the end sample adds sin = 0
    assert n == 3000
    assert q["mean"] == pytest.approx(60.0, abs=1e-9)
    # sum of sin^2 over whole periods of n uniform samples is n / 2, spread over n + 1 samples
    assert q["std"] == pytest.approx(A * math.sqrt(n / (2 * (n + 1))), rel=1e-12)
    assert q["std_over_mean"] == pytest.approx(q["std"] / 60.0, rel=1e-15)
    assert q["stat_min"] == pytest.approx(60.0 - 3 * q["std"], rel=1e-15)
    assert q["max"] == pytest.approx(60.0 + A, rel=1e-6) and q["min"] == pytest.approx(
        60.0 - A, rel=1e-6)
    assert q["loss_events"] == 0 and q["loss_percent"] == 0.0
    assert [p["span"] for p in q["per_span"]] == [2, 3, 4]
    for p in q["per_span"]:
        assert p["mean"] == pytest.approx(60.0, abs=1e-9)
        assert p["std"] == pytest.approx(A / math.sqrt(2), rel=2e-3)
    h = q["histogram"]
    assert sum(h["counts"]) == q["n_samples"] and sum(h["share"]) == pytest.approx(1.0)
    assert h["edges_N"][0] <= q["min"] and h["edges_N"][-1] >= q["max"]
    assert np.allclose(np.diff(h["edges_N"]), 1.0)


@pytest.mark.independent
def test_nonuniform_samples_are_weighted_by_the_time_they_stand_for():
    """The section's mean and sigma on non-uniform samples, by hand: t = 0, 1, 3, 4 s at
    5 m/s over one 20 m span, F = 0, 10, 10, 0 N; each sample stands for half the interval
    to each neighbour (a whole one at the ends): w = 1, 1.5, 1.5, 1 (total 5 s)."""
    t = np.array([0.0, 1.0, 3.0, 4.0])
    q = collection_quality(t, [0.0, 10.0, 10.0, 0.0], 5.0 * t, [0.0, 20.0])
    assert q["mean"] == pytest.approx(30.0 / 5.0, rel=1e-15)
    assert q["std"] == pytest.approx(math.sqrt((36 + 1.5 * 16 + 1.5 * 16 + 36) / 5.0), rel=1e-15)
    # unweighted, the sample statistics would be 5 N and 5 N
    assert abs(q["std"] - 5.0) > 0.1


def test_loss_share_count_and_longest_of_a_sine_below_zero():
    # f = 1 + 2 sin: lost where sin < -1/2, a third of each period, once per period
    dt, T = 1e-4, 0.25
    t = uniform(4.0, dt)
    x = 10.0 * t
    f = 1.0 + 2.0 * np.sin(2 * np.pi * t / T)
    q = collection_quality(t, f, x, np.arange(5) * 10.0, exclude_start=1, exclude_end=1)
    periods = 2.0 / T  # the section is spans 2..3: 2 s
    assert q["loss_events"] == periods
    # linear interpolation of each crossing: error ~ pi dt^2 / (4 sqrt(3) T) per crossing
    tol = 2 * math.pi * dt ** 2 / (4 * math.sqrt(3) * T)
    assert q["loss_longest_s"] == pytest.approx(T / 3, abs=tol)
    assert q["loss_percent"] == pytest.approx(100 / 3, abs=100 * periods * tol / 2.0)
    assert q["loss_longest_m"] == pytest.approx(10.0 * T / 3, abs=10 * tol)
    assert q["loss_percent_distance"] == pytest.approx(q["loss_percent"], rel=1e-9)


def test_loss_by_distance_differs_from_by_time_when_the_speed_does():
    # one loss between t = 1.6 and 1.8 s (piecewise-linear force: crossings exact) while
    # the contact accelerates, x = 10 t + 5 t^2
    dt = 1e-3
    t = uniform(2.0, dt)
    x = 10.0 * t + 5.0 * t ** 2
    f = 10.0 * np.abs(t - 1.7) - 1.0
    q = collection_quality(t, f, x, [0.0, 40.0])
    assert q["loss_events"] == 1
    assert q["loss_longest_s"] == pytest.approx(0.2, abs=1e-12)
    # x(1.8) - x(1.6); x linear between samples: error below 5 dt^2
    assert q["loss_longest_m"] == pytest.approx(2.0 + 5.0 * (3.24 - 2.56), abs=5 * dt ** 2)
    assert q["loss_percent"] == pytest.approx(100 * 0.2 / 2.0, abs=1e-10)
    length = x[-1] - x[0]
    # the contact point covers more ground per second late in the run
    assert q["loss_percent_distance"] == pytest.approx(100 * q["loss_longest_m"] / length,
                                                       rel=1e-12)
    assert q["loss_percent_distance"] == pytest.approx(13.5, abs=1e-3)  # 5.4 m of 40 m


def test_a_record_past_the_busbar_end_gives_the_statistics_of_one_stopping_there():
    # no force once the strip has left the 50 m busbar; 20 Hz low-pass on
    dt, v = 1e-3, 20.0
    t = uniform(3.5, dt)
    x = 1.0 + v * t
    f = 60.0 + 5.0 * np.sin(2 * np.pi * 3.1 * t) + 2.0 * np.sin(2 * np.pi * 13.0 * t)
    f[x > 50.0] = 0.0
    supports = np.arange(6) * 10.0
    short = x <= 50.0
    for end in (0, 1):  # the section reaching the busbar end, and one span short of it
        a = collection_quality(t, f, x, supports, exclude_start=1, exclude_end=end,
                               lowpass_hz=20.0)
        b = collection_quality(t[short], f[short], x[short], supports, exclude_start=1,
                               exclude_end=end, lowpass_hz=20.0)
        for k in ("mean", "std", "max", "min", "loss_percent", "n_samples", "window"):
            assert a[k] == b[k], k
        assert a["loss_events"] == 0
    # a time window to the record's end would have taken the zeros in
    assert np.mean(f) < 0.9 * a["mean"]

    # a record stopping short of the busbar end, 7 m after the section's end (40 m): only
    # the low-pass's edge transient differs there, decayed by exp(-sigma dt) with sigma
    # the slowest pole's decay rate of the 20 Hz Butterworth (wc sin(pi / 8)); bound: ten
    # times the largest force times that decay
    stop = x <= 47.0
    c = collection_quality(t[stop], f[stop], x[stop], supports, exclude_start=1,
                           exclude_end=1, lowpass_hz=20.0)
    a = collection_quality(t, f, x, supports, exclude_start=1, exclude_end=1, lowpass_hz=20.0)
    sigma = 2 * np.pi * 20.0 * np.sin(np.pi / 8)
    bound = 10 * np.abs(f).max() * np.exp(-sigma * (47.0 - 40.0) / v)
    assert c["section"] == a["section"] and c["n_samples"] == a["n_samples"]
    for k in ("mean", "std", "max", "min"):
        assert abs(c[k] - a[k]) < bound, k
    assert c["std"] != a["std"]  # not the same computation: the bound is doing work


def test_the_same_through_pcsim_run(tmp_path):
    """A real run past the busbar's end (the oscillator may leave it) and one stopping at
    it: the same summary statistics, with the section reaching the end span."""
    out = {}
    for t_end in ("0.0", "2.0"):
        d = tmp_path / t_end
        p = subprocess.run([sys.executable, "-m", "pcsim", "run", OSC, "--out", str(d), "-q",
                            "--set", "busbar.n_spans=3", "--set", "busbar.probes=[15.0]",
                            "--set", f"simulation.t_end={t_end}",
                            "--set", "evaluation.exclude_end_spans=0"],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        out[t_end] = json.loads((d / "summary.json").read_text())["contact_force"]
    a, b = out["0.0"], out["2.0"]
    assert a["section"]["x_end_m"] == 30.0
    for k in ("loss_percent", "loss_events", "window", "n_samples"):
        assert a[k] == b[k], k
    # two integrations (IDA's first step, hence KLU's first pivots, follow the end time):
    # the same to round-off
    for k in ("mean", "std", "max", "min"):
        assert a[k] == pytest.approx(b[k], rel=1e-9), k
    assert len(a["peaks"]) == len(b["peaks"])
    for pa, pb in zip(a["peaks"], b["peaks"]):  # (frequency, amplitude) pairs; the peak's
        assert pa == pytest.approx(pb, rel=1e-6)  # interpolation amplifies round-off (4e-8)


# -- acceptance ---------------------------------------------------------------------------

def test_acceptance_rows_pass_fail_and_unset():
    q = {"mean": 60.0, "std": 20.0, "std_over_mean": 1 / 3, "stat_min": 0.0, "max": 120.0,
         "loss_percent": 0.5}
    rows = {r["key"]: r for r in acceptance(q, {
        "fm_min_N": 50.0, "fm_max_N": 55.0, "std_over_mean_max": 0.3, "stat_min_min_N": 0.0,
        "fmax_max_N": None, "loss_percent_max": 1.0}, {"std_over_mean_max": "EN 50367"})}
    assert rows["fm_min_N"]["ok"] is True and rows["fm_max_N"]["ok"] is False
    assert rows["std_over_mean_max"]["ok"] is False
    assert rows["std_over_mean_max"]["source"] == "EN 50367"
    assert rows["stat_min_min_N"]["ok"] is False  # Fm - 3 sigma must exceed 0, not equal it
    assert rows["fmax_max_N"]["ok"] is None and rows["fmax_max_N"]["limit"] is None
    assert rows["loss_percent_max"]["ok"] is True


def test_evaluate_run_reads_limits_and_sources_from_the_config():
    cfg = load_config_dict({"busbar": {"n_spans": 4}, "load": {"speed": 10.0},
                            "evaluation": {"fm_min_N": 65.0, "limits_source": "line spec X",
                                           "exclude_start_spans": 0, "exclude_end_spans": 0}})
    t = uniform(4.0, 1e-3)
    sig = {"contact_force": 60.0 + np.sin(2 * np.pi * 2.0 * t), "pantograph_a1": np.sin(t)}
    r = evaluate_run(t, sig, cfg)
    rows = {a["key"]: a for a in r["acceptance"]}
    assert rows["fm_min_N"]["ok"] is False and rows["fm_min_N"]["source"] == "line spec X"
    assert rows["std_over_mean_max"]["source"].startswith("EN 50367")
    assert r["accepted"] is False
    assert r["section"]["x_end_m"] == support_positions(cfg)[-1] == 40.0


# -- paired comparison --------------------------------------------------------------------

def test_paired_difference_finds_a_known_shift_an_unpaired_view_misses():
    rng = np.random.default_rng(7)
    a = 50.0 + 5.0 * rng.standard_normal(10)          # large seed-to-seed scatter
    b = a + 0.3 + 0.05 * rng.standard_normal(10)      # the same seeds, shifted by 0.3
    d = paired_difference(a, b)
    assert d["n"] == 10 and d["ci_low"] < 0.3 < d["ci_high"] and d["ci_low"] > 0
    assert d["verdict"] == "larger" and d["n_pos"] == 10 and d["n_neg"] == 0
    assert d["p_sign"] == pytest.approx(2 * 0.5 ** 10)
    assert abs(b.mean() - a.mean()) < math.hypot(a.std(ddof=1), b.std(ddof=1))  # unpaired: lost
    r = paired_difference(b, a)  # the other way round: the sign flips
    assert r["verdict"] == "smaller" and r["mean_diff"] == pytest.approx(-d["mean_diff"])


def test_paired_interval_by_hand():
    # d = 1, 2, 3: mean 2, SD 1, t(0.975, 2 dof) = 4.302653 (tables)
    d = paired_difference([0.0, 0.0, 0.0], [1.0, 2.0, 3.0])
    half = 4.302653 / math.sqrt(3)
    assert d["ci_low"] == pytest.approx(2 - half, abs=1e-6)
    assert d["ci_high"] == pytest.approx(2 + half, abs=1e-6)
    assert d["verdict"] == "not resolved"  # the interval holds zero
    one = paired_difference([1.0], [2.0])
    assert one["n"] == 1 and math.isnan(one["ci_low"]) and one["verdict"] == "not resolved"
    with pytest.raises(ValueError, match="one value per seed"):
        paired_difference([1.0, 2.0], [1.0])


# -- configuration ------------------------------------------------------------------------

@pytest.mark.parametrize("key, value, reason", [
    ("exclude_start_spans", -1, "must be >= 0"),
    ("exclude_end_spans", 1.5, "expected an integer"),
    ("lowpass_hz", float("nan"), ""),
    ("histogram_bin_N", 0.0, "must be > 0"),
    ("spectrum_taper", "kaiser", "one of"),
    ("low_peak_band_hz", [3.0, 1.0], "f_low < f_high"),
    ("fm_min_N", 80.0, "below evaluation.fm_max_N"),
    ("exclude_spans", 1, "unknown key"),
    ("loss_percent_max", -0.5, "must be -1 (not checked) or >= 0"),
])
def test_bad_evaluation_keys_name_the_field(key, value, reason):
    ev = {key: value}
    if key == "fm_min_N":
        ev["fm_max_N"] = 70.0
    with pytest.raises(ConfigError) as info:
        load_config_dict({"load": {"speed": 10.0}, "evaluation": ev})
    assert any(k.startswith(f"evaluation.{key}") and reason in r for k, r in info.value.errors), \
        info.value.errors
