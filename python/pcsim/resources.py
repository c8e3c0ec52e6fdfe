"""Resource estimate of a run, checked before it starts.

:func:`estimate_memory` predicts the memory a configuration needs from its size alone
(nothing is allocated), and :func:`check_resources` refuses a configuration whose estimate
exceeds ``limits.max_memory_gb`` with a :class:`~pcsim.config.ConfigError` that carries the
estimate and its parts.  ``pcsim run``, ``pcsim modes`` and :func:`pcsim.simulate` call it.

The model of the estimate (bytes, measured on the Release build and rounded up; the factors
are checked against measured peak resident memory in ``tests/python/test_reliability.py``):

* the sparse model: ``BYTES_PER_NNZ`` per Jacobian nonzero (the assembly triplets and the
  fixed CSC pattern, the constant matrices and their CSR copies, IDA's sparse matrix, the
  KLU factors) and ``BYTES_PER_UNKNOWN`` per unknown (IDA's history and work vectors);
* the output: ``BYTES_PER_OUTPUT_VALUE`` per stored value (samples x signals, plus samples
  x unknowns with ``output.state = true``): the core's growing buffer, the arrays handed to
  Python and the per-signal copies;
* the track irregularity (``load.kind = "vehicle"``): ``BYTES_PER_PROFILE_SAMPLE`` per sample
  of its six profiles (three surfaces, two sides), each ``track.dx`` apart over the car's
  travel, at least ``2 / track.n_min`` (the generator's longest wavelength twice), plus the
  spread of the tires (bogie distance + guide axle distance).

Unknowns: 4 per busbar node (deflection, slope and their rates; nodes = elements + 1, the
elements of the moving window only when ``busbar.window_spans`` is used) plus 2 per
oscillator mass.  Jacobian nonzeros: 28 per node for the busbar (kinematic rows and
element couplings), 8 more per node for the penalty contact (its row and column over every
busbar dof the contact point visits), and a few per mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

from .config import ConfigError

__all__ = ["MemoryEstimate", "estimate_memory", "check_resources",
           "BYTES_PER_NNZ", "BYTES_PER_UNKNOWN", "BYTES_PER_OUTPUT_VALUE",
           "BYTES_PER_PROFILE_SAMPLE"]

BYTES_PER_NNZ = 160.0           # measured 122 B per nonzero (Release build, 7.2e6 nonzeros)
BYTES_PER_UNKNOWN = 256.0       # IDA: about 25 vectors of doubles
BYTES_PER_OUTPUT_VALUE = 32.0   # measured 16 to 26 B per stored double
# measured 32 B peak per sample in pcsim.model.track_profiles (FFT work arrays, faces, sums;
# tracemalloc, 3.3e5 and 6.7e5 samples), doubled for the core's copy and its interpolation
BYTES_PER_PROFILE_SAMPLE = 64.0
N_PROFILES = 6  # running, guiding, stabilizing surfaces x left, right
GB = 1e9


@dataclass(frozen=True)
class MemoryEstimate:
    """Size of a run and the memory it is estimated to need (floats: sizes may be absurd)."""

    elements: float         # busbar elements in the model (the window's when windowed)
    unknowns: float
    jacobian_nnz: float
    output_samples: float
    output_signals: float   # time series stored per sample (including the state columns)
    model_bytes: float      # sparse model, solver and factorization
    output_bytes: float
    profile_samples: float = 0.0  # track irregularity samples, all profiles
    profile_bytes: float = 0.0

    @property
    def total_bytes(self) -> float:
        return self.model_bytes + self.output_bytes + self.profile_bytes

    def describe(self) -> str:
        """One line: the total and its parts with the sizes they come from."""
        text = (f"{_gb(self.total_bytes)} GB = model {_gb(self.model_bytes)} GB "
                f"({_count(self.elements)} busbar elements, {_count(self.unknowns)} unknowns, "
                f"{_count(self.jacobian_nnz)} Jacobian nonzeros) + output "
                f"{_gb(self.output_bytes)} GB ({_count(self.output_samples)} samples x "
                f"{_count(self.output_signals)} signals)")
        if self.profile_samples:
            text += (f" + track irregularity {_gb(self.profile_bytes)} GB "
                     f"({_count(self.profile_samples)} profile samples)")
        return text


def _gb(b: float) -> str:
    return f"{b / GB:.3g}"


def _count(x: float) -> str:
    return f"{x:,.0f}" if x < 1e15 else f"{x:.3g}"


def _values(cfg: Any) -> Mapping[str, Mapping[str, Any]]:
    return cfg.to_dict() if hasattr(cfg, "to_dict") else cfg


def _end_time(v: Mapping[str, Mapping[str, Any]]) -> float:
    t_end = float(v["simulation"]["t_end"])
    if t_end > 0:
        return t_end
    b, load = v["busbar"], v["load"]
    try:
        return (b["n_spans"] * b["span_length"] - load["x0"]) / load["speed"]
    except OverflowError:  # int * float with an absurd int
        return math.inf


def estimate_memory(cfg: Any) -> MemoryEstimate:
    """Memory estimate of a validated configuration (a Config or its resolved dict)."""
    v = _values(cfg)
    b, load = v["busbar"], v["load"]
    w = b.get("window_spans", 0)
    spans = w if 0 < w < b["n_spans"] else b["n_spans"]
    elements = float(spans) * float(b["elements_per_span"])
    nodes = elements + 1.0
    oscillator = load["kind"] == "oscillator"
    masses = float(len(v["oscillator"]["masses"])) if oscillator else 0.0
    unknowns = 4.0 * nodes + 2.0 * masses
    nnz = (28.0 + (8.0 if oscillator else 0.0)) * nodes + 16.0 * masses + 16.0

    t_end = _end_time(v)
    dt = float(v["simulation"]["output_interval"])
    samples = math.floor(t_end / dt) + 2.0 if math.isfinite(t_end / dt) else math.inf
    signals = float(len(b["probes"])) + (3.0 * masses + 3.0 if oscillator else 1.0)
    if v.get("output", {}).get("state", False):
        signals += unknowns
    model_bytes = BYTES_PER_NNZ * nnz + BYTES_PER_UNKNOWN * unknowns
    output_bytes = BYTES_PER_OUTPUT_VALUE * samples * signals
    profile_samples = _profile_samples(v, t_end)
    return MemoryEstimate(elements=elements, unknowns=unknowns, jacobian_nnz=nnz,
                          output_samples=samples, output_signals=signals,
                          model_bytes=model_bytes, output_bytes=output_bytes,
                          profile_samples=profile_samples,
                          profile_bytes=BYTES_PER_PROFILE_SAMPLE * profile_samples)


def _profile_samples(v: Mapping[str, Mapping[str, Any]], t_end: float) -> float:
    """Samples of the track profiles (as pcsim.model.track_profiles makes them), or 0."""
    if v["load"]["kind"] != "vehicle" or "track" not in v:
        return 0.0
    t, veh = v["track"], v["vehicle"]
    travel = max(float(v["load"]["speed"]) * t_end + 1.0, 2.0 / float(t["n_min"]))
    spread = float(veh["bogie_distance"]) + float(veh["guide_axle_distance"])
    n = (travel + spread) / float(t["dx"]) + 1.0
    return N_PROFILES * n if math.isfinite(n) else math.inf


def check_resources(cfg: Any, source: str | None = None,
                    include_output: bool = True) -> MemoryEstimate:
    """Raise :class:`ConfigError` (key ``limits.max_memory_gb``) if the memory estimate of
    ``cfg`` exceeds ``limits.max_memory_gb`` (0 = no limit); return the estimate.

    ``include_output=False`` checks the model alone (for analyses that store no time series,
    such as ``pcsim modes``)."""
    v = _values(cfg)
    est = estimate_memory(cfg)
    if not include_output:
        est = replace(est, output_samples=0.0, output_bytes=0.0, profile_samples=0.0,
                      profile_bytes=0.0)
    limit = float(v.get("limits", {}).get("max_memory_gb", 0.0))
    if limit > 0 and not est.total_bytes <= limit * GB:
        if est.profile_bytes >= max(est.model_bytes, est.output_bytes):
            hint = ("a coarser or shorter track profile (track.dx; track.n_min: each profile "
                    "holds at least 2 / n_min of track)")
        elif est.model_bytes >= est.output_bytes:
            hint = ("fewer busbar elements (busbar.n_spans, busbar.elements_per_span, or a "
                    "moving window busbar.window_spans)")
        else:
            hint = ("fewer output samples or signals (simulation.t_end, "
                    "simulation.output_interval, busbar.probes, output.state)")
        raise ConfigError([("limits.max_memory_gb",
                            f"the run needs an estimated {est.describe()}, more than the "
                            f"limit of {limit:g} GB; use {hint}, or raise the limit "
                            "(0 = no limit)")],
                          source or getattr(cfg, "source", "<dict>"))
    return est
