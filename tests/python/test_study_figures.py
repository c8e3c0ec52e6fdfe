"""Every figure of a study report rendered, with data on every axes, units on the axes and a
caption; and the study's table, `pcsim run`'s summary.json and the paired comparison all
from the one evaluation (issue 13)."""

from pcsim.study.report import read_csv
import json
import re

import pytest

from pcsim.study import load_study, run_study
from pcsim.study import plots as plots_mod

from test_study import SHORT


@pytest.fixture(scope="module")
def study_out(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("figs")
    path = tmp / "study.toml"
    path.write_text(SHORT)
    captured = []
    real_save = plots_mod._save

    def spy(fig, out_dir, stem, caption):
        captured.append((stem, fig, caption))
        return real_save(fig, out_dir, stem, caption)

    mp = pytest.MonkeyPatch()
    mp.setattr(plots_mod, "_save", spy)
    try:
        res = run_study(load_study(path), str(tmp / "out"), workers=2)
    finally:
        mp.undo()
    return tmp / "out", res, captured


_UNIT = re.compile(r", (N|m|Hz|km/h|%|m/s\^2|s)\b|share .*, %")


def test_every_figure_has_data_units_and_a_caption(study_out):
    out, res, captured = study_out
    stems = [s for s, _, _ in captured]
    assert sorted(stems) == sorted(res["figures"])
    for kind in ("contact_force_v80", "difference_v80", "histogram_v80", "spectrum_v80",
                 "mean_sd_vs_speed"):
        assert kind in stems, kind
    for stem, fig, caption in captured:
        for ax in fig.axes:
            assert ax.has_data(), f"{stem}: empty axes"
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                assert _UNIT.search(label), f"{stem}: no unit in {label!r}"
        assert len(caption) > 60 and ("seed" in caption), stem
        assert "section" in caption or stem == "mean_sd_vs_speed", stem
        assert (out / "plots" / f"{stem}.txt").read_text().strip() == caption
        for ext in ("png", "svg"):
            assert (out / "plots" / f"{stem}.{ext}").stat().st_size > 1000
    spectrum = dict((s, f) for s, f, _ in captured)["spectrum_v80"]
    assert spectrum.axes[0].get_ylabel().endswith("m/s^2")  # the signal's unit, from the file
    report = (out / "report.md").read_text()
    for stem, _, caption in captured:
        assert f"plots/{stem}.png" in report and caption in report


def test_run_summary_study_table_and_catalog_agree(study_out):
    out, res, _ = study_out
    with open(out / "cases.csv", newline="") as fh:
        cases = list(read_csv(fh.name))
    for c in cases:
        s = json.loads((out / "cases" / c["id"] / "summary.json").read_text())["contact_force"]
        for k in ("mean", "std", "max", "min", "loss_percent", "mid_peak_hz"):
            if s[k] is None:  # no peak in the band: NaN, written empty / null
                assert c[k] == "", k
            else:
                assert float(c[k]) == s[k], k
        assert s["section"]["first_span"] == int(c["section_first_span"]) == 2
        assert s["lowpass_hz"] == 20.0


def test_summary_csv_carries_the_paired_comparison(study_out):
    out, res, _ = study_out
    with open(out / "summary.csv", newline="") as fh:
        rows = {r["model"]: r for r in read_csv(fh.name)}
    rf, rigid = rows["rigid-flexible"], rows["rigid"]
    assert rf["paired_ref"] == "rigid" and rigid["paired_ref"] == ""
    assert int(rf["std_paired_n"]) == 2
    # no seed key here: each pair is the same two runs, so the difference is exact
    assert float(rf["std_paired_diff"]) == pytest.approx(float(rf["std"]) - float(rigid["std"]),
                                                         rel=1e-12)
    assert int(rf["std_paired_n_larger"]) + int(rf["std_paired_n_smaller"]) == 2
    report = (out / "report.md").read_text()
    assert "within the combined seed spread" not in report
    assert "No seed key: the seeds change nothing" in report


def test_another_evaluation_re_evaluates_without_making_cases_stale(study_out, tmp_path):
    out, res, _ = study_out
    before = {r["id"]: r["std"] for r in res["cases"]}
    path = tmp_path / "study.toml"
    path.write_text(SHORT.replace("exclude_end_spans = 1", "exclude_end_spans = 1\n"
                                                           "lowpass_hz = 5.0"))
    again = run_study(load_study(path), str(out), run=False, plots=False)
    assert {r["status"] for r in again["cases"]} == {"ok"}
    for r in again["cases"]:
        assert r["lowpass_hz"] == 5.0
        assert 0 < r["std"] < before[r["id"]]  # less of the force passes a 5 Hz filter


def _same(a, b):
    """Equal, with NaN equal to NaN (the rows' missing peaks)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (a != a and b != b)
    return a == b


def test_the_workers_evaluation_is_the_re_evaluation_from_the_results(study_out, tmp_path):
    """The tables of a study take each case it has just run from its worker's evaluation
    (stored in the case's summary.json); re-evaluating the same directory reads every
    results file again. Both give the same rows, number for number."""
    out, res, _ = study_out
    path = tmp_path / "study.toml"
    path.write_text(SHORT)
    again = run_study(load_study(path), str(out), run=False, plots=False)
    assert res["n_run"] == len(res["cases"]) and again["n_run"] == 0
    assert [r["id"] for r in again["cases"]] == [r["id"] for r in res["cases"]]
    for a, b in zip(res["cases"], again["cases"]):
        assert a["status"] == "ok" and a.get("spectrum_unit")
        assert _same(a, b), (a["id"], [k for k in a if not _same(a[k], b.get(k))])


def test_a_speed_drawn_while_the_others_run_is_the_one_drawn_after(tmp_path, monkeypatch):
    """A study draws the figures of the speeds whose cases are all back while its last cases
    run (a core idles then): the same figures, byte for byte, as drawing them all from the
    finished directory."""
    path = tmp_path / "study.toml"
    path.write_text(SHORT.replace("speeds_kmh = [80.0]", "speeds_kmh = [60.0, 80.0]"))
    calls = []
    real_speed, real_all = plots_mod.plot_speed, plots_mod.make_plots

    def spy_speed(study, out, speed, rows):
        calls.append(speed)
        return real_speed(study, out, speed, rows)

    def spy_all(*args, **kw):
        calls.append("after the run")
        return real_all(*args, **kw)

    monkeypatch.setattr(plots_mod, "plot_speed", spy_speed)
    monkeypatch.setattr(plots_mod, "make_plots", spy_all)
    out = tmp_path / "out"
    res = run_study(load_study(path), str(out), workers=2)
    assert res["n_run"] == 8 and not res["failed"]
    assert len(calls) == 3 and calls[1] == "after the run", calls
    early, late = calls[0], calls[2]
    assert {early, late} == {60.0, 80.0}
    stems = [f"{kind}_v{early:g}" for kind in ("contact_force", "difference", "histogram",
                                                 "spectrum")]
    before = {s: (out / "plots" / f"{s}.png").read_bytes() for s in stems}
    assert set(res["figures"]) >= set(stems)
    calls.clear()
    run_study(load_study(path), str(out), run=False)
    assert calls == ["after the run", 60.0, 80.0]
    for s in stems:
        assert (out / "plots" / f"{s}.png").read_bytes() == before[s], s
