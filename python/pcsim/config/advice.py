"""Warnings about configurations that are valid but probably not what was meant.

:func:`config_warnings` returns ``(key, message)`` pairs; ``pcsim run``, ``study`` and
``sweep`` print them before running and every case records them in its ``summary.json``
(``warnings``).  Errors (refused input) stay in :mod:`pcsim.config.parameters`.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["MIN_STATISTICS_SAMPLES", "config_warnings"]

# Fewer samples than this in the summary's statistics window give statistics (SD, min,
# max) and spectra that mean little: 50 samples resolve an SD to about 10 % (1/sqrt(2n)).
MIN_STATISTICS_SAMPLES = 50
# A rough share of the run outside the statistics: the summary is evaluated over a busbar
# section by position ([evaluation]), so this is only a heuristic bound, not that section.
SKIP_FRACTION = 0.1


def config_warnings(cfg: Any) -> list[tuple[str, str]]:
    """Warnings for a validated configuration (a Config)."""
    v = cfg.to_dict()
    out: list[tuple[str, str]] = []
    t_end, dt = float(cfg.end_time), v["simulation"]["output_interval"]
    if math.isfinite(t_end) and dt > 0:
        n = math.floor(t_end / dt) + 1
        n_stat = math.floor((1 - SKIP_FRACTION) * t_end / dt) + 1
        if n_stat < MIN_STATISTICS_SAMPLES:
            out.append(("simulation.output_interval",
                        f"gives {n} output samples over the {t_end:g} s run, so the contact-force "
                        f"statistics come from about {n_stat} samples (fewer than "
                        f"{MIN_STATISTICS_SAMPLES}); use a shorter output interval"))
    load = v["load"]
    if load["kind"] == "oscillator":
        b = v["busbar"]
        length = b["n_spans"] * b["span_length"]
        t_exit = (length - load["x0"]) / load["speed"]
        if load["x0"] < 0 or load["x0"] > length:
            out.append(("load.x0", f"{load['x0']:g} m is off the busbar [0, {length:g}] m: the "
                                   "strip has no contact there (counted as contact loss)"))
        elif t_end > t_exit * (1 + 1e-9):
            off = 100 * (t_end - t_exit) / t_end
            out.append(("simulation.t_end",
                        f"the oscillator leaves the busbar at t = {t_exit:.6g} s, so {off:.0f} % "
                        f"of the {t_end:g} s run has no contact (counted as contact loss); give "
                        f"t_end <= {t_exit:.6g} s, or 0 (until it leaves)"))
    return out
