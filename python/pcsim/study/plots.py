"""Study figures (matplotlib, Agg backend): PNG and SVG of each."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from pcsim.io._atomic import atomic_path
from pcsim.metrics import find_spectral_peaks, lowpass

from . import paper
from .evaluate import evaluation_window, read_case, spectrum_of
from .spec import Study

__all__ = ["make_plots"]

FORMATS = ("png", "svg")


def _save(fig, out_dir: str, stem: str) -> list[str]:
    names = []
    for ext in FORMATS:
        path = os.path.join(out_dir, f"{stem}.{ext}")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=ext, dpi=120)
        names.append(os.path.relpath(path, os.path.dirname(out_dir)))
    return names


def _first_ok(rows: list[dict], speed: float, model: str) -> dict | None:
    for r in rows:
        if r["speed_kmh"] == speed and r["model"] == model and r["status"] == "ok":
            return r
    return None


def make_plots(study: Study, out: str, rows: list[dict[str, Any]],
               summary: list[dict[str, Any]]) -> dict[str, list[str]]:
    """Write the figures under ``out/plots``; returns figure key -> relative file names.

    * ``contact_force_v<speed>``: contact force of both models (first ok seed), the
      evaluation window shaded out before its start (paper Figs. 13-16);
    * ``mean_sd_vs_speed``: mean and SD against speed, error bars = spread over the
      seeds, the paper's values for comparison (Fig. 17);
    * ``spectrum_v<speed>``: amplitude spectrum of the spectrum signal, 0 ..
      spectrum_fmax_hz, with the main peaks marked (Figs. 18-21).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = study.params
    plot_dir = os.path.join(out, "plots")
    os.makedirs(plot_dir, exist_ok=True)
    figures: dict[str, list[str]] = {}
    f_label = f"contact force, N{' (low-pass %g Hz)' % p['lowpass_hz'] if p['lowpass_hz'] else ''}"

    for speed in p["speeds_kmh"]:
        fig_f, ax_f = plt.subplots(figsize=(8, 3.5))
        fig_s, ax_s = plt.subplots(figsize=(8, 3.5))
        drawn = False
        for model in p["models"]:
            r = _first_ok(rows, speed, model)
            if r is None:
                continue
            t, sig, _ = read_case(os.path.join(out, r["results_file"]))
            f = sig[p["force_signal"]]
            if p["lowpass_hz"]:
                f = lowpass(t, f, p["lowpass_hz"])
            ax_f.plot(t, f, lw=0.8, label=f"{model} (seed {r['seed']})")
            spec = spectrum_of(t, sig, p).band(0.0, p["spectrum_fmax_hz"])
            line, = ax_s.plot(spec.frequency, spec.value, lw=0.9, label=model)
            for pk in find_spectral_peaks(spec, prominence=p["peak_prominence"],
                                          n=p["n_peaks"]):
                ax_s.plot(pk.frequency, pk.value, "v", color=line.get_color(), ms=5)
                ax_s.annotate(f"{pk.frequency:.2f} Hz", (pk.frequency, pk.value),
                              textcoords="offset points", xytext=(3, 4), fontsize=7,
                              color=line.get_color())
            t0, _ = evaluation_window(t, p)
            drawn = True
        if drawn:
            ax_f.axvspan(0.0, t0, color="0.9", label="not evaluated (start-up)")
        ax_f.set(xlabel="time, s", ylabel=f_label, title=f"Contact force at {speed:g} km/h")
        if drawn:
            ax_f.legend(fontsize=8, loc="best")
            ax_s.legend(fontsize=8)
        ax_s.set(xlabel="frequency, Hz", ylabel=f"amplitude of {p['spectrum_signal']}",
                 title=f"Spectrum of {p['spectrum_signal']} at {speed:g} km/h",
                 xlim=(0.0, p["spectrum_fmax_hz"]))
        for fig in (fig_f, fig_s):
            fig.tight_layout()
        figures[f"contact_force_v{speed:g}"] = _save(fig_f, plot_dir, f"contact_force_v{speed:g}")
        figures[f"spectrum_v{speed:g}"] = _save(fig_s, plot_dir, f"spectrum_v{speed:g}")
        plt.close(fig_f)
        plt.close(fig_s)

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    for k, (key, label) in enumerate((("mean", "mean contact force, N"),
                                      ("std", "SD of contact force, N"))):
        ax = axes[k]
        for model in p["models"]:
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
    axes[0].set_title("Mean (error bars: SD over seeds)", fontsize=9)
    axes[1].set_title("Standard deviation", fontsize=9)
    fig.tight_layout()
    figures["mean_sd_vs_speed"] = _save(fig, plot_dir, "mean_sd_vs_speed")
    plt.close(fig)
    return figures
