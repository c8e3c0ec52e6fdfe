"""Solver options: the one place their defaults are made.

``pcsim run`` (pcsim.model.solver_options, from a config's ``[solver]`` section) and the
multibody API (pcsim.multibody.System.run) both build their ``_core.SolverOptions`` here, so a
model gets the same integrator settings whichever way it is run. ``_core.SolverOptions()``
alone carries IDA's own defaults (BDF order 5, no Jacobian-reuse tuning), which are not
pcsim's: a four-body flexible chain took 25 s with them against 5.9 s with these (issue 16).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from . import _core
from .config.parameters import SOLVER

__all__ = ["defaults", "options"]


def defaults() -> dict[str, Any]:
    """The ``[solver]`` section's defaults (docs/config.md, with their basis)."""
    return {p.name: p.default for p in SOLVER.params if p.alternative_for is None}


def options(settings: Mapping[str, Any] | None = None, *, multibody: bool, t_end: float,
            output_interval: float, t0: float = 0.0, store_states: bool = False
            ) -> _core.SolverOptions:
    """SolverOptions from ``[solver]`` settings (missing keys: the section's defaults), with
    the automatic values (0 in the schema) resolved for a model with (`multibody`) or without
    multibody systems; each rule's reason is in the schema's documentation of its key."""
    s = {**defaults(), **(settings or {})}
    unknown = set(s) - set(defaults())
    if unknown:
        raise ValueError(f"solver: unknown option(s) {sorted(unknown)}; known: {sorted(defaults())}")
    o = _core.SolverOptions()
    o.rtol = s["rtol"]
    o.error_norm = s["error_norm"]  # see solver.error_norm
    o.klu_ordering = s["klu_ordering"]
    o.step_report = s["step_report"]
    o.kinematic_elimination = s["kinematic_elimination"]
    o.atol = s["atol"] or (1e-9 if multibody else 1e-8)  # see solver.atol
    if s["rotation_tolerance"] == "norm":  # see solver.rotation_tolerance
        o.atol_rotation = o.rtol + o.atol
    o.lever_tolerances = s["busbar_rotation_tolerance"] == "deflection"  # see the key
    # see solver.velocity_tolerance_hz and solver.modal_velocity_tolerance_hz
    o.atol_rate = 2.0 * math.pi * s["velocity_tolerance_hz"]
    o.atol_rate_modal = 2.0 * math.pi * s["modal_velocity_tolerance_hz"]
    o.max_step, o.initial_step = s["max_step"], s["initial_step"]
    if o.initial_step == 0.0 and multibody:
        o.initial_step = 1e-5  # see solver.initial_step
    o.max_steps = s["max_steps"]
    o.atol_multiplier = s["atol_multiplier"] or (1e-3 if multibody else 1e-6)  # see the key
    o.max_order = s["max_order"] or (2 if multibody else 5)  # see solver.max_order
    # A new Jacobian once cj has moved 5 % (IDA: 25 %): the multibody models then converge in
    # 1.01 Newton iterations per step instead of 1.65-2.07, at the same accuracy; measured on
    # the car with the rigid-flexible pantograph, 1.5 s, 100 m / 1 km: core time 11.3 -> 8.9 s
    # and 42.7 -> 30.4 s (benchmarks/README.md). The oscillator's iterations are cheap and its
    # KLU setups 4x more frequent with it: no gain there.
    # Between those setups the multibody partials (automatic differentiation of every
    # element, 2-4 ms on the car) are kept for up to 1 000 steps and only the iteration
    # matrix dF/dy + cj dF/dy' is re-formed for the new cj; a Newton convergence failure, a
    # restart, or Newton slowing down (more than 1.3 iterations per step since they were
    # evaluated: a mechanism whose Jacobian changes along the run) evaluates them anew. It
    # changes Newton's iteration matrix only, not the error test. Measured on the car (6
    # spans, 20 and 80 km/h, both pantographs, against converged references): the same
    # worst errors as fresh Jacobians, 1.04-1.09 Newton iterations per step, at 80 km/h 0.54-
    # 0.64x the core time of fresh ones (50 steps, the earlier default: 0.91-0.98x); the
    # four-speed study's results within 3.3e-4 of those with 50; on the slider-crank (a full
    # turn) 1.06x the fresh steps, 2.7x without the Newton trigger (benchmarks/README.md,
    # tests/cpp/test_multibody_slider_crank.cpp).
    if multibody:
        o.delta_cj_setup = 0.05
        o.jacobian_reuse_steps = 1000
    o.step_hold_min = s["step_hold"] or (0.7 if multibody else 1.0)  # see solver.step_hold
    o.t0 = t0
    o.t_end = t_end
    o.output_interval = output_interval
    o.store_states = store_states
    return o
