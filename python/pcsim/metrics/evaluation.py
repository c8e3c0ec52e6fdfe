"""The one evaluation of a run, from its signals and its configuration's ``[evaluation]``.

``pcsim run`` (summary.json), ``pcsim study`` and ``pcsim sweep`` all call
:func:`evaluate_run`, so the same names mean the same numbers everywhere: the
contact-force indices over the busbar section of ``evaluation.exclude_*_spans`` after the
``evaluation.lowpass_hz`` low-pass (:func:`pcsim.metrics.collection_quality`), the
acceptance table, and the spectrum of ``evaluation.spectrum_signal`` over the time the
contact point spends in that section, with its main peaks.

The configuration is read as a plain nested mapping (``Config.to_dict()`` or the
``values`` of a sweep case), so this module needs no more than numpy and scipy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .quality import acceptance, collection_quality
from .spectra import amplitude_spectrum, find_spectral_peaks

__all__ = ["STAT_KEYS", "PEAK_KEYS", "LIMIT_SOURCES", "evaluate_run", "support_positions",
           "contact_position", "uniform_grid", "evaluation_values"]

# Scalar indices of a run (the columns of the study and sweep tables).
STAT_KEYS = ("mean", "std", "std_over_mean", "max", "min", "stat_max", "stat_min",
             "loss_percent", "loss_percent_distance", "loss_events", "loss_longest_s",
             "loss_longest_m")
PEAK_KEYS = ("low_peak_hz", "low_peak_amp", "mid_peak_hz", "mid_peak_amp")

# Where each acceptance limit's default comes from (evaluation.limits_source names the
# source of a limit the user set).
LIMIT_SOURCES = {
    "std_over_mean_max": "EN 50367: sigma_max = 0.3 Fm",
    "stat_min_min_N": "EN 50367 / EN 50119: statistical minimum Fm - 3 sigma > 0",
}
_DEFAULTS = {"std_over_mean_max": 0.3, "stat_min_min_N": 0.0}


def evaluation_values(values: Any) -> dict[str, Any]:
    """The ``[evaluation]`` section of a config (Config or nested mapping)."""
    d = values.to_dict() if hasattr(values, "to_dict") else values
    return dict(d["evaluation"])


def support_positions(values: Any) -> np.ndarray:
    """Busbar support positions in m (x = i * span_length, i = 0 .. n_spans): the
    section boundaries.  The one place that knows where the supports are."""
    d = values.to_dict() if hasattr(values, "to_dict") else values
    b = d["busbar"]
    return np.arange(int(b["n_spans"]) + 1, dtype=float) * float(b["span_length"])


def contact_position(t: np.ndarray, signals: Mapping[str, Any], values: Any) -> np.ndarray:
    """The contact point's position at each sample: ``evaluation.position_signal`` if the
    run has it, else ``load.x0 + load.speed * t``."""
    d = values.to_dict() if hasattr(values, "to_dict") else values
    name = d["evaluation"]["position_signal"]
    if name in signals:
        return np.asarray(signals[name], dtype=float)
    return float(d["load"]["x0"]) + float(d["load"]["speed"]) * np.asarray(t, dtype=float)


def uniform_grid(t: Any, signals: Mapping[str, Any]) -> tuple[np.ndarray, dict]:
    """The samples on the uniform output grid: the core also stores the end time itself,
    which may lie less than one output interval after the last grid point; that sample
    is dropped (the filter and the spectrum need uniform sampling)."""
    t = np.asarray(t, dtype=float)
    signals = dict(signals)
    if t.size >= 3:
        dt = np.diff(t)
        if abs(dt[-1] - np.median(dt)) > 1e-6 * np.median(dt):
            t = t[:-1]
            signals = {k: np.asarray(v)[:-1] for k, v in signals.items()}
    return t, signals


def _limits(ev: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, str]]:
    """The limits that are set (the "not checked" values mapped to None), and their sources."""
    user = ev.get("limits_source") or "user setting"
    lim = {
        "fm_min_N": ev["fm_min_N"] or None,
        "fm_max_N": ev["fm_max_N"] or None,
        "std_over_mean_max": ev["std_over_mean_max"] or None,
        "stat_min_min_N": ev["stat_min_min_N"] if ev["check_stat_min"] else None,
        "fmax_max_N": ev["fmax_max_N"] or None,
        "loss_percent_max": ev["loss_percent_max"] if ev["loss_percent_max"] >= 0 else None,
    }
    src = {}
    for k in lim:
        if k in _DEFAULTS and ev[k] == _DEFAULTS[k]:
            src[k] = LIMIT_SOURCES[k]
        else:
            src[k] = user
    return lim, src


def evaluate_run(t: Any, signals: Mapping[str, Any], values: Any,
                 spectrum: bool = True, units: Mapping[str, str] | None = None
                 ) -> dict[str, Any]:
    """Evaluate a run: contact-force indices over the section, acceptance, spectral peaks.

    ``values``: the run's configuration (a Config or its ``to_dict()``).  Returns the
    dict of :func:`pcsim.metrics.collection_quality` plus ``acceptance`` (rows of
    :func:`pcsim.metrics.acceptance`), ``accepted`` (all set limits met), and with
    ``spectrum``: ``peaks`` (``[[Hz, amplitude], ...]``), the band peaks of
    :data:`PEAK_KEYS`, ``spectrum`` (how it was computed), ``spectrum_resolution_hz`` and
    (given ``units``, the signals' units) ``spectrum_unit``.
    Raises KeyError naming ``evaluation.force_signal`` / ``spectrum_signal`` for a
    signal the run lacks, ValueError for a section that holds no whole span.
    """
    ev = evaluation_values(values)
    t, signals = uniform_grid(t, signals)
    name = ev["force_signal"]
    if name not in signals:
        raise KeyError(f"evaluation.force_signal: signal {name!r} not in the results "
                       f"(available: {', '.join(sorted(signals)) or 'none'})")
    x = contact_position(t, signals, values)
    q = collection_quality(t, signals[name], x, support_positions(values),
                           exclude_start=ev["exclude_start_spans"],
                           exclude_end=ev["exclude_end_spans"],
                           lowpass_hz=ev["lowpass_hz"] or None,
                           threshold=ev["loss_threshold_N"], histogram_bin=ev["histogram_bin_N"])
    lim, src = _limits(ev)
    q["acceptance"] = acceptance(q, lim, src)
    checked = [r["ok"] for r in q["acceptance"] if r["ok"] is not None]
    q["accepted"] = all(checked) if checked else None
    if spectrum:
        q.update(spectral_peaks(t, signals, ev, q["window"]))
        if units:
            q["spectrum_unit"] = units.get(ev["spectrum_signal"], "")
    return q


def spectrum_of(t: np.ndarray, signals: Mapping[str, Any], ev: Mapping[str, Any],
                window: tuple[float, float]):
    """Amplitude spectrum of ``evaluation.spectrum_signal`` over ``window`` (the section's
    time span)."""
    name = ev["spectrum_signal"]
    if name not in signals:
        raise KeyError(f"evaluation.spectrum_signal: signal {name!r} not in the results "
                       f"(available: {', '.join(sorted(signals))})")
    return amplitude_spectrum(t, signals[name], window=tuple(window),
                              detrend=ev["spectrum_detrend"], taper=ev["spectrum_taper"])


def spectral_peaks(t: np.ndarray, signals: Mapping[str, Any], ev: Mapping[str, Any],
                   window: tuple[float, float]) -> dict[str, Any]:
    spec = spectrum_of(t, signals, ev, window)
    prom = ev["peak_prominence"]
    out: dict[str, Any] = {"peaks": [[p.frequency, p.value] for p in find_spectral_peaks(
        spec, fmax=ev["spectrum_fmax_hz"], prominence=prom, n=ev["n_peaks"])]}
    for band in ("low", "mid"):
        lo, hi = ev[f"{band}_peak_band_hz"]
        found = find_spectral_peaks(spec, fmin=lo, fmax=hi, prominence=prom, n=1)
        out[f"{band}_peak_hz"] = found[0].frequency if found else math.nan
        out[f"{band}_peak_amp"] = found[0].value if found else math.nan
    out["spectrum"] = spec.describe()
    out["spectrum_resolution_hz"] = spec.resolution_hz
    return out


def summary_evaluation(t: Any, signals: Mapping[str, Any], values: Any
                       ) -> tuple[dict[str, Any] | None, str | None]:
    """The evaluation written to a run's summary.json: ``(result, None)``, ``(None, None)``
    for a run without a contact force (e.g. a moving force), or ``(None, reason)``.  A
    spectrum that cannot be taken (its signal missing) is reported in
    ``result["spectrum_error"]`` without losing the contact-force indices."""
    ev = evaluation_values(values)
    if ev["force_signal"] not in signals or len(t) == 0:
        return None, None
    try:
        result = evaluate_run(t, signals, values, spectrum=False)
    except (ValueError, KeyError, IndexError) as exc:
        return None, str(exc).strip("'\"")
    try:
        tu, su = uniform_grid(t, signals)
        result.update(spectral_peaks(tu, su, ev, result["window"]))
    except (ValueError, KeyError) as exc:
        result["spectrum_error"] = str(exc).strip("'\"")
    lp = f"low-pass {ev['lowpass_hz']:g} Hz" if ev["lowpass_hz"] else "unfiltered"
    result["note"] = (f"over {result['section']['text']} (evaluation.exclude_start_spans = "
                      f"{ev['exclude_start_spans']}, exclude_end_spans = "
                      f"{ev['exclude_end_spans']}); {lp}; contact lost where force <= "
                      f"{ev['loss_threshold_N']:g} N")
    return result, None


def section_force(t: Any, signals: Mapping[str, Any], values: Any
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, x, f)`` in the evaluated section: the contact force filtered as
    :func:`evaluate_run` filters it (``evaluation.lowpass_hz``, where the strip is on the
    busbar), at the samples whose contact position lies in the section."""
    from .contact import _lowpass
    from .quality import evaluation_section

    ev = evaluation_values(values)
    t, signals = uniform_grid(t, signals)
    x = contact_position(t, signals, values)
    s = support_positions(values)
    on = (x >= s[0]) & (x <= s[-1])
    t_on, x_on = t[on], x[on]
    f_on = np.asarray(signals[ev["force_signal"]], dtype=float)[on]
    if ev["lowpass_hz"]:
        f_on = _lowpass(t_on, f_on, ev["lowpass_hz"])
    sec = evaluation_section(s, ev["exclude_start_spans"], ev["exclude_end_spans"],
                             (x_on[0], x_on[-1]), step=float(np.max(np.diff(x_on))))
    m = (x_on >= sec.x_start) & (x_on <= sec.x_end)
    return t_on[m], x_on[m], f_on[m]
