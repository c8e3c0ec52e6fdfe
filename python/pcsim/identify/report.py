"""The identification's outputs: tables (CSV with units), the identified preset, plots and
the report."""

from __future__ import annotations

import datetime as _dt
import math
import os
import tomllib
from typing import Any

import numpy as np

from pcsim.config.toml_writer import format_toml_value
from pcsim.io._atomic import atomic_path
from pcsim.study.report import write_csv

__all__ = ["write_outputs", "preset_text", "paper_findings"]

_UNITS = {"mean": "N", "std": "N", "max": "N", "min": "N", "stat_max": "N", "stat_min": "N",
          "std_over_mean": "-", "loss_percent": "%", "loss_percent_distance": "%",
          "loss_events": "-", "loss_longest_s": "s", "loss_longest_m": "m",
          "low_peak_hz": "Hz", "mid_peak_hz": "Hz", "low_peak_amp": "signal unit",
          "mid_peak_amp": "signal unit"}


def _g(x: float, digits: int = 4) -> str:
    if x is not None and math.isinf(x):
        return "unbounded"
    return "nan" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _write_text(path: str, text: str) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)


def _tables(result: dict) -> dict[str, list[dict]]:
    ident, s, best = result["ident"], result["search"], result["best"]
    ida, J = result["identifiability"], result["J"]
    P, T = ident.parameters, ident.targets
    names = [p.key for p in P]
    params = []
    for j, p in enumerate(P):
        x, se = float(best.x[j]), float(ida["se"][j])
        params.append({"parameter": p.key, "unit": p.unit, "identified": x, "se": se,
                       "ci95_low": max(p.lower, x - ida["t95"] * se),
                       "ci95_high": min(p.upper, x + ida["t95"] * se),
                       "lower": p.lower, "upper": p.upper, "scale": p.scale,
                       "models": " ".join(p.models),
                       "fixed_by_data": "yes" if ida["fixed"][j] else "no",
                       "at_bound": "yes" if p.key in ida["at_bound"] else "no",
                       "basis": p.basis})
    z = s.z(best.mean)
    targets = []
    for k, t in enumerate(T):
        targets.append({"model": t.model, "speed_kmh": t.speed_kmh, "metric": t.metric,
                        "unit": _UNITS.get(t.metric, ""), "target": t.value, "sigma": t.sigma,
                        "seed_spread": math.sqrt(s.seed_var[k]), "s_eff": float(s.scale[k]),
                        "predicted": float(best.mean[k]),
                        "residual": float(best.mean[k] - t.value), "z": float(z[k]),
                        "within_2s": "yes" if abs(z[k]) <= 2 else "no", "basis": t.basis})
    sens = []
    dxdu = s.box.dphys_du(best.u)
    for k, t in enumerate(T):
        row: dict[str, Any] = {"target": t.label, "unit": _UNITS.get(t.metric, "")}
        for j, n in enumerate(names):
            dy_dx = J[k, j] / dxdu[j]
            y = best.mean[k]
            row[f"elasticity {n}"] = (float(dy_dx * best.x[j] / y)
                                      if y and math.isfinite(y) else math.nan)
            row[f"dz/du {n}"] = float(result["J_z"][k, j])
        sens.append(row)
    corr = [{"parameter": a, **{b: float(ida["corr"][i, j]) for j, b in enumerate(names)}}
            for i, a in enumerate(names)]
    runs = []
    for r in s.runs:
        row = {"run": r.index, "stage": r.stage, "objective": r.objective,
               "surrogate_objective": r.predicted}
        row.update({n: float(r.x[j]) for j, n in enumerate(names)})
        runs.append(row)
    cv = []
    for f in result["folds"]:
        run = f["run"]
        for k, t in enumerate(T):
            if f["mask"][k]:
                row = {"held_out": f["group"], "target": t.label, "value": t.value,
                       "predicted": float(run.mean[k]), "z": float(s.z(run.mean)[k])}
                row.update({n: float(f["x"][j]) for j, n in enumerate(names)})
                cv.append(row)
    return {"parameters": params, "targets": targets, "sensitivities": sens,
            "correlation": corr, "runs": runs, "cross_validation": cv}


def preset_text(result: dict, out_path: str) -> str:
    """The identified values as a study file (the identification's study with them set):
    `pcsim study` runs it as it runs the study.  Labelled as identified, with the bounds,
    targets and objective it came from."""
    ident, best = result["ident"], result["best"]
    study = ident.study
    raw = tomllib.loads(study.text)
    st = dict(raw.pop("study"))
    st.pop("model", None)
    out_dir = os.path.dirname(os.path.abspath(out_path))
    if st.get("base"):
        st["base"] = os.path.relpath(os.path.join(ident.study_dir, st["base"]), out_dir)
    st["seeds"] = list(study.params["seeds"]) if "seeds" not in st else st["seeds"]
    # the report of a study of this preset says what it is, and why it differs from the
    # targets in the identification's words (the study's own note is about the defaults)
    st["description"] = (f"Identified preset ({os.path.basename(ident.source)}): "
                         + str(st.get("description", "")))
    if "discrepancy_note" in st or ident.params["discussion"]:
        st["discrepancy_note"] = ident.params["discussion"] or (
            "The free parameters were identified from the targets of "
            f"{os.path.basename(ident.source)}; its report gives the residuals.")
    everywhere = [p for p in ident.parameters if set(p.models) == set(study.params["models"])]
    scoped = [p for p in ident.parameters if p not in everywhere]
    value = {p.key: float(best.x[j]) for j, p in enumerate(ident.parameters)}
    lines = [
        "# IDENTIFIED PRESET, not a default: written by `pcsim identify` from",
        f"#   {os.path.relpath(ident.source, out_dir)} "
        f"({_dt.date.today().isoformat()}); objective {best.objective:.4g} over "
        f"{len(ident.targets)} targets.",
        "# The values below were fitted to the identification's targets within the stated",
        "# bounds; every other value is the study's (the defaults' provenance is in",
        "# docs/config.md). See the identification report for their uncertainty and which",
        "# of them the targets fix.", "#"]
    for p in ident.parameters:
        lines.append(f"#   {p.key} = {value[p.key]:.6g} {p.unit} (bounds {p.lower:g}-{p.upper:g};"
                     f" {p.basis})")
    lines += ["", "[study]"]
    for k, v in st.items():
        if isinstance(v, dict):
            continue
        lines.append(f"{k} = {format_toml_value(v)}")
    sections: dict[str, dict] = {k: dict(v) for k, v in raw.items() if isinstance(v, dict)}
    for p in everywhere:
        sec, _, name = p.key.partition(".")
        sections.setdefault(sec, {})[name] = value[p.key]
    for sec, entries in sections.items():
        lines += ["", f"[{sec}]"]
        lines += [f"{k} = {format_toml_value(v)}" for k, v in entries.items()]
    for name in study.params["models"]:
        table = dict(study.models[name]["overrides"])
        if table.get("pantograph.model_file"):  # relative to the study file: re-anchor it
            table["pantograph.model_file"] = os.path.relpath(
                os.path.join(ident.study_dir, table["pantograph.model_file"]), out_dir)
        for p in scoped:
            if name in p.models:
                table[p.key] = value[p.key]
        lines += ["", f"[study.model.{name}]"]
        note = study.models[name]["note"]
        if note:
            lines.append(f"note = {format_toml_value(note)}")
        lines += [f"{format_toml_value(k)} = {format_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _short(model: str) -> str:
    return {"rigid": "R", "rigid-flexible": "RF"}.get(model, model)


def paper_findings(result: dict) -> list[dict]:
    """The paper's findings (its section 4) checked at the identified values, where the
    targets hold what a finding needs."""
    ident, s, best = result["ident"], result["search"], result["best"]
    by = {(t.model, t.speed_kmh, t.metric): k for k, t in enumerate(ident.targets)}
    speeds = ident.study.params["speeds_kmh"]
    rows = []

    def get(model, speed, metric):
        k = by.get((model, speed, metric))
        return (None, None) if k is None else (best.mean[k], ident.targets[k].value)

    for model in ("rigid", "rigid-flexible"):
        pts = [(v, *get(model, v, "std")) for v in speeds]
        pts = [p for p in pts if p[1] is not None]
        if len(pts) >= 2:
            v = np.array([p[0] for p in pts])
            ours = np.polyfit(v, [p[1] for p in pts], 1)[0] * 60
            paper = np.polyfit(v, [p[2] for p in pts], 1)[0] * 60
            rows.append({"finding": f"SD of the {model} model does not grow with speed",
                         "paper": f"{paper:+.3f} N per 60 km/h (fit over {len(pts)} speeds)",
                         "identified": f"{ours:+.3f} N per 60 km/h",
                         "reproduced": "yes" if abs(ours) <= max(2 * abs(paper), 0.1) else "no"})
    ratios = []
    for v in speeds:
        r, rp = get("rigid", v, "std")
        f, fp = get("rigid-flexible", v, "std")
        if r is not None and f is not None:
            ratios.append((v, f / r - 1, fp / rp - 1))
    if ratios:
        ours = ", ".join(f"{v:g}: {a:+.1%}" for v, a, _ in ratios)
        paper = ", ".join(f"{v:g}: {b:+.1%}" for v, _, b in ratios)
        rep = all(a < 0 and abs(a - b) <= 0.05 for _, a, b in ratios)
        rows.append({"finding": "flexible links lower the SD (by 11-15 %)", "paper": paper,
                     "identified": ours, "reproduced": "yes" if rep else "no"})
    for metric, what in (("mid_peak_hz", "head-acceleration peak near 9.2 Hz, speed-independent"),
                         ("low_peak_hz", "low peak moving with speed (about speed / 20 m)")):
        got = [(v, m, *get(m, v, metric)) for v in speeds for m in ("rigid", "rigid-flexible")]
        got = [g for g in got if g[2] is not None]
        if got:
            zs = [s.z(best.mean)[by[(m, v, metric)]] for v, m, *_ in got]
            rows.append({"finding": what,
                         "paper": ", ".join(f"{v:g} {_short(m)}: {b:.2f}" for v, m, _, b in got),
                         "identified": ", ".join(f"{v:g} {_short(m)}: {a:.2f}"
                                                 for v, m, a, _ in got),
                         "reproduced": "yes" if all(abs(z) <= 2 for z in zs) else
                         f"no (|z| up to {max(abs(z) for z in zs):.1f})"})
    return rows


def _plots(out: str, result: dict) -> dict[str, str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["search"]
    os.makedirs(os.path.join(out, "plots"), exist_ok=True)
    figs = {}
    fig, ax = plt.subplots(figsize=(7, 4))
    runs = [r for r in s.runs if math.isfinite(r.objective) and not r.stage.startswith("cv")]
    stages = sorted({r.stage for r in runs})
    for st in stages:
        rs = [r for r in runs if r.stage == st]
        ax.semilogy([r.index for r in rs], [max(r.objective, 1e-12) for r in rs], "o", label=st)
    best, xs, ys = math.inf, [], []
    for r in runs:
        if r.stage in ("design", "search", "explore"):
            best = min(best, r.objective)
            xs.append(r.index)
            ys.append(best)
    ax.semilogy(xs, ys, "k-", label="best so far")
    ax.set_xlabel("run (parameter set)")
    ax.set_ylabel("objective: sum of squared standardised residuals [-]")
    ax.set_title("Identification convergence")
    ax.legend(fontsize=8)
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(os.path.join(out, "plots", f"convergence.{ext}"))
    plt.close(fig)
    figs["convergence"] = "plots/convergence.png"

    ident, bestrun = result["ident"], result["best"]
    metrics = list(dict.fromkeys(t.metric for t in ident.targets))
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.4), squeeze=False)
    for ax, m in zip(axes[0], metrics):
        ks = [k for k, t in enumerate(ident.targets) if t.metric == m]
        for model, mk in zip(ident.study.params["models"], "os^dv"):
            kk = [k for k in ks if ident.targets[k].model == model]
            if not kk:
                continue
            sp = [ident.targets[k].speed_kmh for k in kk]
            ax.errorbar(sp, [ident.targets[k].value for k in kk],
                        yerr=[1.96 * s.scale[k] for k in kk], fmt=mk, mfc="none",
                        label=f"target {model}")
            ax.plot(sp, [bestrun.mean[k] for k in kk], mk + "-", label=f"identified {model}")
        ax.set_xlabel("speed [km/h]")
        ax.set_ylabel(f"{m} [{_UNITS.get(m, '')}]")
        ax.set_title(m)
    axes[0][0].legend(fontsize=7)
    fig.suptitle("Targets (bars: 95 % of the combined uncertainty) and the identified runs",
                 fontsize=9)
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(os.path.join(out, "plots", f"targets.{ext}"))
    plt.close(fig)
    figs["targets"] = "plots/targets.png"
    return figs


def _md_table(rows: list[dict], cols: list[str], fmt=None) -> list[str]:
    fmt = fmt or {}
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            cells.append(fmt[c](v) if c in fmt else (_g(v) if isinstance(v, float) else str(v)))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def write_outputs(out: str, result: dict, plots: bool = True,
                  preset: str | None = None) -> dict[str, Any]:
    ident, s, best, ida = (result["ident"], result["search"], result["best"],
                           result["identifiability"])
    tabs = _tables(result)
    for name, rows in tabs.items():
        if rows:
            write_csv(os.path.join(out, f"{name}.csv"), rows, list(rows[0]))
    _write_text(os.path.join(out, "identified.toml"),
                preset_text(result, os.path.join(out, "identified.toml")))
    if preset:
        _write_text(preset, preset_text(result, preset))
    figs = _plots(out, result) if plots else {}
    ev = result["evaluator"]
    findings = paper_findings(result) if ident.study.params["reference"] == "paper" else []
    L = [f"# Identification report", ""]
    if ident.params["description"]:
        L += [ident.params["description"], ""]
    n_cases = len(ident.seeds)
    L += [f"- Identification file: `{ident.source}`; study `{ident.study.source}`; seeds "
          f"{', '.join(map(str, ident.seeds))} at every parameter set (common random numbers).",
          f"- {len(s.runs)} parameter sets run in full ({ev.cases_run} cases run by this "
          f"command, {n_cases} seeds per speed and model), {_g(result['wall_s'], 4)} s of wall "
          f"time; objective at the best run {best.objective:.4g} over {len(ident.targets)} "
          f"targets (run {best.index}, stage {best.stage}).",
          "- Method: Latin-hypercube design plus the box centre, then rounds of SciPy's "
          "differential evolution on a thin-plate-spline surrogate (scipy.interpolate."
          "RBFInterpolator) of the standardised residuals, each round's optimum run in full; "
          "forward differences at the best run; covariance (J^T J)^-1 of the standardised "
          "residuals (Gauss-Newton).",
          f"- Weights: each residual is divided by s = sqrt(sigma^2 + s_seed^2 (1/n_seeds + "
          f"1/target_runs)), target_runs = {ident.params['target_runs']}; s_seed is the "
          f"seed spread of the metric at the box centre over "
          f"{s.noise_dof + 1} seeds (the fit seeds and identify.noise_seeds "
          f"{ident.params['noise_seeds'] or 'none'}).", ""]
    if ev.failures:
        L += [f"**{len(ev.failures)} case(s) failed** (their parameter sets count as not run):",
              ""] + [f"- {f}" for f in ev.failures[:10]] + [""]
    L += ["## Identified parameters", ""]
    L += _md_table(tabs["parameters"], ["parameter", "unit", "identified", "se", "ci95_low",
                                        "ci95_high", "lower", "upper", "fixed_by_data",
                                        "at_bound", "basis"])
    L += ["", f"`ci95`: +-{ida['t95']:.3g} SE (Gauss-Newton; Student's t for the "
          f"{s.noise_dof} degrees of freedom of the seed-spread estimate), clipped to the "
          "bounds. `fixed_by_data`: that interval covers less than half of the bound interval "
          "(in the parameter's scale). A parameter marked `no` is not determined by these "
          "targets: its value is one of many that fit as well.", ""]
    if ida["pairs"]:
        L += ["Parameters that trade off (|correlation| > 0.9): " + "; ".join(
            f"{a} and {b} ({c:+.2f})" for a, b, c in ida["pairs"]), ""]
    if ida["unresolved"]:
        L += ["Combinations the targets do not resolve (singular value < 1: moving along them "
              "across the whole box changes the chi-square by less than one):", ""]
        for u in ida["unresolved"]:
            L.append(f"- singular value {u['singular_value']:.3g}: "
                     + ", ".join(f"{k} {v:+.2f}" for k, v in u["direction"].items()))
        L.append("")
    L += ["Singular values of the standardised sensitivity matrix: "
          + ", ".join(f"{v:.3g}" for v in ida["singular_values"]), ""]
    L += ["## Residual per target", ""]
    L += _md_table(tabs["targets"], ["model", "speed_kmh", "metric", "unit", "target", "sigma",
                                     "seed_spread", "s_eff", "predicted", "residual", "z",
                                     "within_2s", "basis"])
    L += ["", "## Sensitivities at the identified values", "",
          "Elasticities (x / y) dy/dx of each target's seed mean, by forward differences of "
          f"{ident.params['fd_step']:g} of each bound interval.", ""]
    cols = ["target"] + [c for c in tabs["sensitivities"][0] if c.startswith("elasticity")]
    L += _md_table(tabs["sensitivities"], cols)
    L += ["", "## Correlation of the parameter estimates", ""]
    L += _md_table(tabs["correlation"], list(tabs["correlation"][0]))
    if tabs["cross_validation"]:
        L += ["", "## Cross-validation (leave one speed out)", "",
              "Each held-out speed: the surrogate fitted to the other speeds' targets, its "
              "optimum run in full at the held-out speed.", ""]
        L += _md_table(tabs["cross_validation"], list(tabs["cross_validation"][0]))
    if findings:
        L += ["", "## The paper's findings at the identified values", ""]
        L += _md_table(findings, ["finding", "paper", "identified", "reproduced"])
        L += ["", "R: rigid, RF: rigid-flexible. Reproduced: the slope within twice the "
              "paper's (or 0.1 N per 60 km/h); the flexible-minus-rigid SD negative and within "
              "5 points of the paper's at every speed; each peak within 2 combined "
              "uncertainties."]
        at = [p.key for p in ident.parameters if p.key in ida["at_bound"]]
        if at:
            L += ["", "At a bound of its stated range (the targets pull beyond what the bounds "
                  "allow): " + ", ".join(at) + "."]
    if ident.params["discussion"]:
        L += ["", "## Reason for the differences", "", ident.params["discussion"]]
    if figs:
        L += ["", "## Figures", "", f"![convergence]({figs['convergence']})", "",
              "Objective of every full run (by stage) and the best so far.", "",
              f"![targets]({figs['targets']})", "",
              "Targets with 95 % of their combined uncertainty, and the identified runs."]
    L += ["", "## Search log", "", "```"] + result["log"] + ["```", "",
          "Files: parameters.csv, targets.csv, sensitivities.csv, correlation.csv, runs.csv, "
          "cross_validation.csv, identified.toml (the preset: a study file), plots/, "
          "cases/PARAMETER-SET/CASE/ (each run as `pcsim run` writes it)."]
    _write_text(os.path.join(out, "report.md"), "\n".join(L) + "\n")
    return {"identified": {p["parameter"]: p["identified"] for p in tabs["parameters"]},
            "se": {p["parameter"]: p["se"] for p in tabs["parameters"]},
            "ci95": {p["parameter"]: [p["ci95_low"], p["ci95_high"]] for p in tabs["parameters"]},
            "fixed_by_data": {p["parameter"]: p["fixed_by_data"] == "yes"
                              for p in tabs["parameters"]},
            "objective": best.objective, "best_run": best.index,
            "findings": findings, "preset": preset or os.path.join(out, "identified.toml")}
