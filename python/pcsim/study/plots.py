"""Study figures (matplotlib, Agg backend): PNG and SVG of each, and its caption.

Every figure is drawn from the cases' results files with the cases' own [evaluation]
(the same filter and section as the tables), and carries a caption, under the figure and
in ``plots/<stem>.txt`` (which the report prints under it), saying which seeds, which
filter and which section it shows.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from pcsim.io import read_results
from pcsim.io._atomic import atomic_path
from pcsim.metrics import find_spectral_peaks, lowpass
from pcsim.metrics.evaluation import (contact_position, spectrum_of, support_positions,
                                      uniform_grid)

from . import paper
from .spec import Study

__all__ = ["make_plots", "plot_speed", "FORMATS"]

FORMATS = ("png", "svg")
_CAPTION_WIDTH = 150  # characters per caption line under a figure
_HARMONICS = 5        # multiples of speed / span drawn (more only clutter a slow run's plot)


def _save(fig, out_dir: str, stem: str, caption: str) -> list[str]:
    """Write ``stem`` as PNG and SVG (caption under the axes) and ``stem.txt``."""
    import textwrap

    lines = textwrap.wrap(caption, _CAPTION_WIDTH)
    fig.text(0.01, 0.005, "\n".join(lines), ha="left", va="bottom", fontsize=7,
             wrap=False)
    fig.tight_layout(rect=(0, 0.03 + 0.035 * len(lines), 1, 1))
    names = []
    for ext in FORMATS:
        path = os.path.join(out_dir, f"{stem}.{ext}")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=ext, dpi=120)
        names.append(os.path.relpath(path, os.path.dirname(out_dir)))
    with atomic_path(os.path.join(out_dir, f"{stem}.txt")) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(caption + "\n")
    return names


def _series(out: str, row: dict, cfg) -> dict[str, Any]:
    """One ok case: time, position, the filtered force on the busbar, signals and units."""
    t, sig, _, units = read_results(os.path.join(out, row["results_file"]), return_units=True)
    t, sig = uniform_grid(t, sig)
    ev = cfg.section("evaluation")
    x = contact_position(t, sig, cfg)
    s = support_positions(cfg)
    on = (x >= s[0]) & (x <= s[-1])
    f = np.asarray(sig[ev["force_signal"]], dtype=float)[on]
    if ev["lowpass_hz"]:
        f = lowpass(t[on], f, ev["lowpass_hz"])
    return {"t": t, "x_on": x[on], "f_on": f, "signals": sig, "units": units, "ev": ev,
            "supports": s, "row": row}


def _mark_supports(ax, supports: np.ndarray, section: dict | None) -> None:
    if section:  # shading first, the support lines over it
        ax.axvspan(supports[0], section["x_start_m"], color="0.88", zorder=0)
        ax.axvspan(section["x_end_m"], supports[-1], color="0.88", zorder=0)
    for xs in supports:
        ax.axvline(xs, color="0.45", lw=0.6, ls=":", zorder=0.5)


def _filter_text(ev: dict) -> str:
    return (f"zero-phase low-pass {ev['lowpass_hz']:g} Hz (4th-order Butterworth)"
            if ev["lowpass_hz"] else "unfiltered")


def _seeds_text(seeds: list[int]) -> str:
    return "seed " + str(seeds[0]) if len(seeds) == 1 else \
        "seeds " + ", ".join(map(str, seeds))


def _start(out: str):
    """pyplot on the Agg backend, and the plot directory (made if missing)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot_dir = os.path.join(out, "plots")
    os.makedirs(plot_dir, exist_ok=True)
    return plt, plot_dir


def make_plots(study: Study, out: str, rows: list[dict[str, Any]],
               summary: list[dict[str, Any]], *,
               done: dict[float, dict[str, list[str]]] | None = None) -> dict[str, list[str]]:
    """Write the figures under ``out/plots``; returns figure key -> relative file names, in
    the order of the study's speeds, then ``mean_sd_vs_speed``.

    Per speed (:func:`plot_speed`; ``done``: the figures of speeds already drawn, speed ->
    its figures, as the study draws each speed once its cases have all run):
    ``contact_force_v<speed>`` (force against position, supports dotted, the
    section unshaded, each model's first seed and its envelope over the seeds: paper
    Figs. 13-16 by position); ``difference_v<speed>`` (each model minus the first model,
    seed by seed); ``histogram_v<speed>`` (the force's distribution in the section, all
    seeds); ``spectrum_v<speed>`` (amplitude spectrum of the spectrum signal, unit on
    the axis, peaks interpolated and marked, lines at speed / busbar span and speed /
    beam span, the irregularity's band limit and the paper's peaks: Figs. 18-21).
    Over speeds: ``mean_sd_vs_speed`` (Fig. 17).
    """
    figures: dict[str, list[str]] = {}
    for speed in study.params["speeds_kmh"]:
        if done and speed in done:
            figures.update(done[speed])
        else:
            figures.update(plot_speed(study, out, speed, rows))
    figures.update(_plot_over_speeds(study, out, rows, summary))
    return figures


def plot_speed(study: Study, out: str, speed: float,
               rows: list[dict[str, Any]]) -> dict[str, list[str]]:
    """The four figures of one speed (see :func:`make_plots`) from its rows of ``rows``;
    none if it has no case that is ok."""
    plt, plot_dir = _start(out)
    p = study.params
    models = p["models"]
    cases = {c.id: c for c in study.cases}
    figures: dict[str, list[str]] = {}
    data: dict[str, list[dict]] = {}
    for model in models:
        ok = sorted((r for r in rows if r["speed_kmh"] == speed and r["model"] == model
                     and r["status"] == "ok"), key=lambda r: r["seed"])
        data[model] = [_series(out, r, cases[r["id"]].config) for r in ok]
    any_case = next((d[0] for d in data.values() if d), None)
    if any_case is None:
        return figures
    ev, supports = any_case["ev"], any_case["supports"]
    section = any_case["row"].get("section")
    sec_text = section["text"] if section else "the whole record"
    v = speed / 3.6
    tag = f"v{speed:g}"

    # -- contact force against position, envelope over the seeds ---------------------
    fig, ax = plt.subplots(figsize=(9, 3.8))
    for model in models:
        d = data[model]
        if not d:
            continue
        n = min(c["x_on"].size for c in d)
        x = d[0]["x_on"][:n]
        stack = np.array([c["f_on"][:n] for c in d])
        line, = ax.plot(x, stack[0], lw=0.7, label=f"{model}, seed {d[0]['row']['seed']}")
        if len(d) > 1:
            ax.fill_between(x, stack.min(axis=0), stack.max(axis=0), color=line.get_color(),
                            alpha=0.2, lw=0, label=f"{model}, envelope of {len(d)} seeds")
    _mark_supports(ax, supports, section)
    ax.set(xlabel="contact position x, m", ylabel="contact force, N",
           title=f"Contact force against position at {speed:g} km/h",
           xlim=(supports[0], supports[-1]))
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    seeds = sorted({c["row"]["seed"] for d in data.values() for c in d})
    figures[f"contact_force_{tag}"] = _save(fig, plot_dir, f"contact_force_{tag}", (
        f"Contact force at {speed:g} km/h against the contact point's position, "
        f"{_filter_text(ev)}; line: the first seed of each model, "
        + (f"band: min to max over {_seeds_text(seeds)}" if len(seeds) > 1 else
           f"{_seeds_text(seeds)} only (no envelope)")
        + f"; dotted: busbar supports; unshaded: the evaluated section, {sec_text}."))
    plt.close(fig)

    # -- each model minus the first, seed by seed ------------------------------------
    ref = models[0]
    if len(models) > 1 and data[ref]:
        fig, ax = plt.subplots(figsize=(9, 3.5))
        drawn = False
        for model in models[1:]:
            by_seed = {c["row"]["seed"]: c for c in data[model]}
            diffs, color = [], None
            for a in data[ref]:
                b = by_seed.get(a["row"]["seed"])
                if b is None:
                    continue
                n = min(a["x_on"].size, b["x_on"].size)
                # same speed, same output grid: the samples are at the same positions
                diffs.append(b["f_on"][:n] - a["f_on"][:n])
                ln, = ax.plot(a["x_on"][:n], diffs[-1], lw=0.5, alpha=0.5, color=color)
                color = ln.get_color()
                drawn = True
            if diffs:
                n = min(d.size for d in diffs)
                ax.plot(a["x_on"][:n], np.mean([d[:n] for d in diffs], axis=0), lw=1.2,
                        color=color, label=f"{model} - {ref}, mean of {len(diffs)} seed pairs")
        _mark_supports(ax, supports, section)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set(xlabel="contact position x, m", ylabel="force difference, N",
               title=f"Contact force, each model minus {ref}, at {speed:g} km/h",
               xlim=(supports[0], supports[-1]))
        if drawn:
            ax.legend(fontsize=7, loc="upper right")
        figures[f"difference_{tag}"] = _save(fig, plot_dir, f"difference_{tag}", (
            f"Contact force of each model minus that of {ref} on the same irregularity "
            f"seed at {speed:g} km/h, {_filter_text(ev)}; thin: each seed pair "
            f"({_seeds_text(seeds)}), thick: their mean; dotted: supports; unshaded: the "
            f"evaluated section, {sec_text}."))
        plt.close(fig)

    # -- histogram of the force in the section ---------------------------------------
    fig, ax = plt.subplots(figsize=(6, 3.5))
    width = ev["histogram_bin_N"]
    pooled = {}
    for model in models:
        vals = []
        for c in data[model]:
            sec = c["row"].get("section")
            m = (c["x_on"] >= sec["x_start_m"]) & (c["x_on"] <= sec["x_end_m"]) \
                if sec else slice(None)
            vals.append(c["f_on"][m])
        if vals:
            pooled[model] = np.concatenate(vals)
    if pooled:
        lo = np.floor(min(v.min() for v in pooled.values()) / width) * width
        hi = np.ceil(max(v.max() for v in pooled.values()) / width) * width
        edges = np.arange(lo, hi + 0.5 * width, width)
        if edges.size < 2:
            edges = np.array([lo, lo + width])
        for model, vals in pooled.items():
            ax.hist(vals, bins=edges, weights=np.full(vals.size, 100.0 / vals.size),
                    histtype="step", lw=1.2, label=model)
    ax.set(xlabel="contact force, N", ylabel="share of the section's samples, %",
           title=f"Contact-force distribution at {speed:g} km/h")
    ax.legend(fontsize=7)
    figures[f"histogram_{tag}"] = _save(fig, plot_dir, f"histogram_{tag}", (
        f"Distribution of the contact force at {speed:g} km/h in the evaluated section "
        f"({sec_text}), {_filter_text(ev)}, bins of {width:g} N, the samples of "
        f"{_seeds_text(seeds)} pooled per model."))
    plt.close(fig)

    # -- spectrum ---------------------------------------------------------------------
    fig, ax = plt.subplots(figsize=(9, 3.8))
    unit, res = "", None
    for model in models:
        d = data[model]
        if not d:
            continue
        c = d[0]
        spec = spectrum_of(c["t"], c["signals"], ev, c["row"]["window"]).band(
            0.0, ev["spectrum_fmax_hz"])
        res = spec.resolution_hz
        unit = c["units"].get(ev["spectrum_signal"], "")
        found = find_spectral_peaks(spec, prominence=ev["peak_prominence"], n=ev["n_peaks"])
        # the peaks' frequencies go into the legend (labels at the peaks would overlap
        # where the models share a resonance)
        line, = ax.plot(spec.frequency, spec.value, lw=0.9,
                        label=f"{model}, seed {c['row']['seed']}; peaks "
                        + ", ".join(f"{pk.frequency:.2f}" for pk in found) + " Hz")
        for pk in found:
            ax.plot(pk.frequency, pk.value, "v", color=line.get_color(), ms=5)
    cfg = cases[any_case["row"]["id"]].config
    span = float(cfg["busbar.span_length"])
    n_harm = min(_HARMONICS, int(ev["spectrum_fmax_hz"] * span / v))
    lines_text = [f"dashed: speed / busbar span ({v:.2f} / {span:g} m = {v / span:.3f} Hz)"
                  + (f" and its multiples up to {n_harm}" if n_harm > 1 else "")]
    for k in range(1, n_harm + 1):
        ax.axvline(k * v / span, color="tab:gray", lw=0.5, ls="--", zorder=0)
    if "track" in cfg.to_dict():
        beam = float(cfg["track.beam_span"])
        ax.axvline(v / beam, color="tab:brown", lw=0.8, ls="-.", zorder=0)
        lines_text.append(f"dash-dot: speed / beam span ({beam:g} m) = {v / beam:.3f} Hz")
        f_band = float(cfg["track.n_max"]) * v
        if f_band < ev["spectrum_fmax_hz"]:
            ax.axvspan(f_band, ev["spectrum_fmax_hz"], color="0.93", zorder=0)
            lines_text.append(
                f"shaded: above speed x track.n_max = {v:.2f} m/s x "
                f"{cfg['track.n_max']:g} 1/m = {f_band:.1f} Hz the irregularity has no "
                "content (it is generated up to n_max), so the spectrum falls there")
    if p["reference"] == "paper":
        marks = []
        for model in models:
            ref_pk = paper.spectral_peaks(speed, model)
            if ref_pk:
                marks += [ref_pk["low"], ref_pk["mid"], *ref_pk["extra"]]
        for fr in sorted(set(marks)):
            ax.plot(fr, 0.0, "k^", ms=6, clip_on=False, zorder=5)
        if marks:
            lines_text.append("black triangles: the paper's peak frequencies (Figs. 18-21)")
    if ev["spectrum_log"]:
        ax.set_yscale("log")
    ax.set(xlabel="frequency, Hz",
           ylabel=f"amplitude of {ev['spectrum_signal']}, {unit or 'signal unit'}",
           title=f"Spectrum of {ev['spectrum_signal']} at {speed:g} km/h"
           + (f" (resolution {res:.3f} Hz)" if res else ""),
           xlim=(0.0, ev["spectrum_fmax_hz"]))
    ax.legend(fontsize=7, loc="upper right")
    figures[f"spectrum_{tag}"] = _save(fig, plot_dir, f"spectrum_{tag}", (
        f"Single-sided amplitude spectrum ({ev['spectrum_taper']} window, coherent gain "
        f"corrected; detrend {ev['spectrum_detrend']}) of {ev['spectrum_signal']} over "
        f"the time the contact point spends in the evaluated section ({sec_text}), "
        f"unfiltered, the first seed of each model; resolution 1 / section time = "
        f"{res:.3f} Hz; peaks interpolated between bins, one per resonance; "
        + "; ".join(lines_text) + "."))
    plt.close(fig)
    return figures


def _plot_over_speeds(study: Study, out: str, rows: list[dict[str, Any]],
                      summary: list[dict[str, Any]]) -> dict[str, list[str]]:
    """Mean and SD against speed (Fig. 17)."""
    plt, plot_dir = _start(out)
    p = study.params
    models = p["models"]
    figures: dict[str, list[str]] = {}
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    ev = study.evaluation
    for k, (key, label) in enumerate((("mean", "mean contact force Fm, N"),
                                      ("std", "SD of the contact force, N"))):
        ax = axes[k]
        for model in models:
            rs = [s for s in summary if s["model"] == model and s["n_ok"]]
            v = np.array([s["speed_kmh"] for s in rs])
            y = np.array([s[key] for s in rs])
            e = np.nan_to_num(np.array([s[key + "_spread"] for s in rs]))
            h = ax.errorbar(v, y, yerr=e, marker="o", capsize=3, label=f"pcsim {model}")
            if p["reference"] == "paper":
                ref = [(sp, paper.contact_force(sp, model)) for sp in p["speeds_kmh"]]
                ref = [(sp, d[key]) for sp, d in ref if d]
                if ref:
                    ax.plot(*zip(*ref), ls="--", marker="s", mfc="none",
                            color=h[0].get_color(), label=f"paper {model}")
        ax.set(xlabel="speed, km/h", ylabel=label)
        ax.legend(fontsize=7)
    axes[0].set_title("Mean", fontsize=9)
    axes[1].set_title("Standard deviation", fontsize=9)
    first = next((r for r in rows if r["status"] == "ok" and r.get("section")), None)
    figures["mean_sd_vs_speed"] = _save(fig, plot_dir, "mean_sd_vs_speed", (
        f"Mean and SD of the contact force against speed over the evaluated section"
        f"{' (' + first['section']['text'] + ')' if first else ''}, "
        f"{_filter_text(ev) if ev else ''}; points: mean over {_seeds_text(p['seeds'])}, "
        "error bars: SD over the seeds (ddof = 1); dashed: the paper's Tables 4-7."))
    plt.close(fig)
    return figures
