"""Study outputs: summary.csv, cases.csv, the printed table and report.md."""

from __future__ import annotations

import csv
import datetime as _dt
import io
import math
from typing import Any

from pcsim.config.toml_writer import format_toml_value
from pcsim.io._atomic import atomic_path

from . import paper
from .evaluate import PEAK_KEYS, STAT_KEYS
from .spec import Study

__all__ = ["SUMMARY_COLUMNS", "CASE_COLUMNS", "format_table", "write_csv", "write_report"]

_METRICS = STAT_KEYS + PEAK_KEYS + ("wall_time_s", "steps")
SUMMARY_COLUMNS = (["speed_kmh", "model", "status", "n_seeds", "n_ok", "not_ok"]
                   + [c for k in _METRICS for c in (k, k + "_spread")])
CASE_COLUMNS = (["id", "speed_kmh", "model", "seed", "status", "message"] + list(_METRICS)
                + ["peaks", "results_file"])


def _cell(value: Any) -> Any:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    if isinstance(value, list):
        return " ".join(f"{f:.4g}Hz:{a:.4g}" for f, a in value)
    return "" if value is None else value


def write_csv(path: str, rows: list[dict[str, Any]], columns: list[str]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in columns])
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())


def _pm(value: float, spread: float, digits: int = 2) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    text = f"{value:.{digits}f}"
    if spread is not None and math.isfinite(spread):
        text += f" ± {spread:.{digits}f}"
    return text


def _table(header: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def _main_table(summary: list[dict[str, Any]]) -> str:
    header = ["Speed, km/h", "Model", "Mean, N", "SD, N", "Max, N", "Min, N",
              "Stat. max (mean+3σ), N", "Stat. min (mean-3σ), N", "Contact loss, %",
              "Losses", "Seeds ok"]
    body = []
    for s in summary:
        body.append([f"{s['speed_kmh']:g}", s["model"]]
                    + [_pm(s[k], s[k + "_spread"]) for k in
                       ("mean", "std", "max", "min", "stat_max", "stat_min", "loss_percent")]
                    + [_pm(s["loss_events"], s["loss_events_spread"], 1),
                       f"{s['n_ok']}/{s['n_seeds']}" + (f" ({s['not_ok']})" if s["not_ok"] else "")])
    return _table(header, body)


def format_table(summary: list[dict[str, Any]]) -> str:
    """The printed table (like the paper's Tables 4-7): value ± SD over the seeds."""
    cols = [("Speed", 6), ("Model", 16), ("Mean N", 15), ("SD N", 13), ("Max N", 15),
            ("Min N", 15), ("StatMax N", 15), ("StatMin N", 15), ("Loss %", 13), ("ok", 5)]
    lines = [" ".join(f"{n:>{w}}" for n, w in cols)]
    for s in summary:
        vals = [f"{s['speed_kmh']:g}", s["model"]] + [
            _pm(s[k], s[k + "_spread"]) for k in
            ("mean", "std", "max", "min", "stat_max", "stat_min", "loss_percent")] + [
            f"{s['n_ok']}/{s['n_seeds']}"]
        lines.append(" ".join(f"{v:>{w}}" for v, (_, w) in zip(vals, cols)))
    return "\n".join(lines)


def _exceeds(diff: float, spread: float) -> bool:
    """Whether |pcsim - paper| is beyond both the seed spread and the paper's rounding."""
    tol = max(spread if math.isfinite(spread) else 0.0, paper.ROUNDING)
    return abs(diff) > tol


def _paper_tables(study: Study, summary: list[dict[str, Any]]) -> tuple[str, str, int]:
    header = ["Speed, km/h", "Model", "Quantity", "pcsim", "Paper", "Diff", "Rel. diff",
              "Beyond spread?"]
    body, flagged = [], 0
    for s in summary:
        ref = paper.contact_force(s["speed_kmh"], s["model"])
        if ref is None or not s["n_ok"]:
            continue
        for key, label in (("mean", "mean, N"), ("std", "SD, N"), ("max", "max, N"),
                           ("min", "min, N")):
            d = s[key] - ref[key]
            beyond = _exceeds(d, s[key + "_spread"])
            flagged += beyond
            body.append([f"{s['speed_kmh']:g}", s["model"], label,
                         _pm(s[key], s[key + "_spread"]), f"{ref[key]:.2f}", f"{d:+.2f}",
                         f"{100 * d / ref[key]:+.1f} %", "**yes**" if beyond else "no"])
    cf = _table(header, body) if body else "_No case matches a paper table entry._"

    header = ["Speed, km/h", "Model", "Peak", "pcsim, Hz", "Paper, Hz", "Rel. diff",
              "pcsim amplitude", "Paper amplitude", "Beyond spread?"]
    body = []
    for s in summary:
        ref = paper.spectral_peaks(s["speed_kmh"], s["model"])
        if ref is None or not s["n_ok"]:
            continue
        for band, amps in (("low", paper.LOW_AMPLITUDE), ("mid", paper.MID_AMPLITUDE)):
            f, fs = s[f"{band}_peak_hz"], s[f"{band}_peak_hz_spread"]
            r = ref[band]
            amp_ref = amps.get((s["speed_kmh"], s["model"]))
            if math.isfinite(f):
                d = f - r
                beyond = _exceeds(d, fs)
                flagged += beyond
                rel, flag = f"{100 * d / r:+.1f} %", "**yes**" if beyond else "no"
            else:
                rel, flag = "-", "**no peak found**"
                flagged += 1
            body.append([f"{s['speed_kmh']:g}", s["model"],
                         "low (moves with speed)" if band == "low" else "near 9.2 Hz",
                         _pm(f, fs), f"{r:.2f}", rel,
                         _pm(s[f"{band}_peak_amp"], s[f"{band}_peak_amp_spread"], 3),
                         "-" if amp_ref is None else f"{amp_ref:.2f}", flag])
        for extra in ref["extra"]:
            body.append([f"{s['speed_kmh']:g}", s["model"], "further peak", "see main peaks",
                         f"{extra:.2f}", "-", "-", "-", "-"])
    peaks = _table(header, body) if body else "_No case matches a paper spectrum._"
    return cf, peaks, flagged


def _sd_statements(study: Study, summary: list[dict[str, Any]]) -> list[str]:
    models = study.params["models"]
    if not {"rigid", "rigid-flexible"} <= set(models):
        return ["_The SD comparison needs models named 'rigid' and 'rigid-flexible'._"]
    out = []
    for speed in study.params["speeds_kmh"]:
        by = {s["model"]: s for s in summary if s["speed_kmh"] == speed and s["n_ok"]}
        if "rigid" not in by or "rigid-flexible" not in by:
            out.append(f"- {speed:g} km/h: not both models evaluated.")
            continue
        a, b = by["rigid"], by["rigid-flexible"]
        d = b["std"] - a["std"]
        spread = math.hypot(*(x if math.isfinite(x) else 0.0
                              for x in (a["std_spread"], b["std_spread"])))
        verdict = "smaller" if d < 0 else ("larger" if d > 0 else "equal")
        sig = (" (beyond the combined seed spread "
               f"{spread:.3f} N)" if abs(d) > spread else
               f" (within the combined seed spread {spread:.3f} N)")
        ref = (paper.contact_force(speed, "rigid"), paper.contact_force(speed, "rigid-flexible"))
        ref_text = ""
        if all(ref) and study.params["reference"] == "paper":
            rd = ref[1]["std"] - ref[0]["std"]
            ref_text = f"; paper: {rd:+.2f} N ({100 * rd / ref[0]['std']:+.0f} %)"
        out.append(f"- {speed:g} km/h: the rigid-flexible SD is **{verdict}** than the rigid "
                   f"one: {b['std']:.3f} vs {a['std']:.3f} N, {d:+.3f} N "
                   f"({100 * d / a['std']:+.1f} %){sig}{ref_text}.")
    return out


def write_report(path: str, study: Study, summary: list[dict[str, Any]],
                 rows: list[dict[str, Any]], figures: dict[str, list[str]],
                 run_info: dict[str, Any]) -> None:
    """report.md: tables, figures, paper comparison, solver statistics, the full config."""
    p = study.params
    L: list[str] = ["# pcsim study report", ""]
    if p["description"]:
        L += [p["description"], ""]
    L += [f"- pcsim version: {run_info.get('pcsim_version', 'unknown')}",
          f"- study config: `{study.source}`",
          f"- written: {_dt.datetime.now(_dt.timezone.utc).isoformat(timespec='seconds')}",
          f"- cases: {len(rows)} ({sum(r['status'] == 'ok' for r in rows)} ok); run now: "
          f"{run_info.get('n_run', 0)}, wall time of this invocation "
          f"{run_info.get('wall_s', float('nan')):.1f} s with {run_info.get('workers')} worker(s)",
          f"- evaluation window: from {p['window_start_s']:g} s to "
          f"{'the end of each run' if not p['window_end_s'] else '%g s' % p['window_end_s']}; "
          f"contact force {'low-pass filtered at %g Hz (4th-order Butterworth, zero-phase)' % p['lowpass_hz'] if p['lowpass_hz'] else 'unfiltered'}; "
          f"contact lost where force <= {p['loss_threshold_N']:g} N",
          f"- spread: SD over the seeds {p['seeds']} (ddof = 1; '-' for one seed); "
          f"seed key: {('`' + p['seed_key'] + '`') if p['seed_key'] else 'none (the seeds change nothing in this model, so the spread is zero)'}",
          ""]
    L += ["## Models", ""]
    for m in p["models"]:
        spec = study.models[m]
        over = ", ".join(f"`{k} = {format_toml_value(v)}`" for k, v in spec["overrides"].items())
        L.append(f"- **{m}**: {spec['note'] or '(no note)'}; overrides: {over or 'none'}")
    L += ["", "## Contact force (cf. the paper's Tables 4-7)", "",
          "Value ± SD over the seeds.", "", _main_table(summary), ""]
    L += ["## Rigid-flexible against rigid: SD of the contact force", ""]
    L += _sd_statements(study, summary) + [""]

    flagged = 0
    if p["reference"] == "paper":
        cf, peaks, flagged = _paper_tables(study, summary)
        L += ["## Comparison with the paper", "", f"Reference: {paper.CITATION}.", "",
              "'Beyond spread?' is yes where |pcsim - paper| exceeds both the seed spread "
              f"and the paper's rounding ({paper.ROUNDING} N or Hz).", "",
              "### Contact force (Tables 4-7)", "", cf, "",
              "### Spectral peaks of the head acceleration (Figs. 18-21)", "",
              f"Low band {p['low_peak_band_hz']} Hz, mid band {p['mid_peak_band_hz']} Hz; "
              "amplitudes in the unit of the signal (the paper states none).", "", peaks, ""]
        L += ["### Reason for the differences", "",
              f"{flagged} value(s) differ from the paper by more than the seed spread.", ""]
        note = p["discrepancy_note"].strip()
        L += ["<!-- from study.discrepancy_note in the study config -->",
              f"> {note}" if note else
              "> _No reason recorded yet: set `study.discrepancy_note` in the study config._",
              ""]

    L += ["## Spectral peaks per case", "",
          f"Main peaks (up to {p['n_peaks']}, prominence >= {p['peak_prominence']:g} of the "
          f"band maximum) in 0-{p['spectrum_fmax_hz']:g} Hz of `{p['spectrum_signal']}`. "
          + next((r["spectrum"] + "." for r in rows if r.get("spectrum")), ""), "",
          _table(["Case", "Status", "Peaks (Hz: amplitude)"],
                 [[r["id"], r["status"], _cell(r.get("peaks")) or "-"] for r in rows]), ""]

    L += ["## Figures", ""]
    for key, files in figures.items():
        png = next((f for f in files if f.endswith(".png")), files[0])
        L += [f"### {key}", "", f"![{key}]({png})", "",
              "Also: " + ", ".join(f"[{f.rsplit('.', 1)[1]}]({f})" for f in files), ""]

    L += ["## Solver statistics and wall times", "",
          _table(["Case", "Status", "Wall s", "Steps", "Residual evals", "Jacobian evals",
                  "Nonlinear fails", "Error-test fails", "Message"],
                 [[r["id"], r["status"], _pm(r.get("wall_time_s", math.nan), None),
                   _fmt_int(r.get("steps")),
                   _fmt_int((r.get("solver_stats") or {}).get("residual_evals")),
                   _fmt_int((r.get("solver_stats") or {}).get("jacobian_evals")),
                   _fmt_int((r.get("solver_stats") or {}).get("nonlinear_failures")),
                   _fmt_int((r.get("solver_stats") or {}).get("error_test_failures")),
                   (r.get("message") or "").replace("|", "/").replace("\n", " ")]
                  for r in rows]), ""]

    L += ["## Configuration", "", "### Study file", "", "```toml", study.text.rstrip(), "```", ""]
    if study.base_text:
        L += [f"### Base case config (`{p['base']}`)", "", "```toml",
              study.base_text.rstrip(), "```", ""]
    for m, cfg in study.model_configs.items():
        L += [f"### Resolved case config of model {m} (at {p['speeds_kmh'][0]:g} km/h; "
              f"other speeds differ only in `{p['speed_key']}`"
              + (f" and `{p['seed_key']}`" if p["seed_key"] else "") + ")", "",
              "```toml", cfg.to_toml().rstrip(), "```", ""]
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write("\n".join(L))


def _fmt_int(v: Any) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{int(v)}"
