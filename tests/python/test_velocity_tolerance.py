"""solver.velocity_tolerance_hz: velocity-level unknowns held to atol x 2 pi f. The key reaches
the integrator's atol_rate, bad values are errors naming the key, and the car's contact force
stays at a converged reference's with the default and with a 10x looser velocity test, where
the looser test takes fewer steps (it binds on the content above f only)."""

import math

import numpy as np
import pytest

from pcsim import _core, simulate, solver
from pcsim.config import ConfigError, load_config_dict

CAR = {"load": {"kind": "vehicle", "speed_kmh": 80, "x0": 5.0}, "busbar": {"n_spans": 4},
       "simulation": {"t_end": 1.0}, "pantograph": {"model": "rigid-flexible"}}


def _car(solver_keys):
    r = simulate({**CAR, "solver": solver_keys})
    assert r.ok, r.message
    return r.signals["contact_force"][r.time > 0.3], r.stats


def test_the_key_reaches_the_solver_and_bad_values_name_it():
    def rate(keys, multibody):
        return solver.options(keys, multibody=multibody, t_end=1.0,
                              output_interval=1e-3).atol_rate
    for mb in (True, False):
        assert rate({}, mb) == pytest.approx(2 * math.pi * 100.0, rel=1e-15)
        assert rate({"velocity_tolerance_hz": 1000.0}, mb) == pytest.approx(
            2 * math.pi * 1000.0, rel=1e-15)
    assert _core.SolverOptions().atol_rate == pytest.approx(2 * math.pi * 100.0, rel=1e-15)
    for bad in (0.0, -100.0, float("nan"), "fast"):
        with pytest.raises(ConfigError, match="solver.velocity_tolerance_hz"):
            load_config_dict({"solver": {"velocity_tolerance_hz": bad}})


@pytest.mark.self_check
def test_the_car_against_a_converged_reference_at_100_and_1000_hz():
    ref, _ = _car({"max_order": 5, "rtol": 1e-8, "atol": 1e-10})
    default, s_default = _car({})
    loose, s_loose = _car({"velocity_tolerance_hz": 1000.0})
    # the velocity test sets steps at 80 km/h: 10x looser, fewer steps (measured 3 736 ->
    # 2 224; the study's car on 6 spans 9 877 -> 5 467, README, Performance)
    assert s_loose["steps"] < 0.9 * s_default["steps"], (s_loose["steps"], s_default["steps"])
    # measured: SD -0.003 % and -0.009 % off, largest differences 0.019 and 0.055 N
    for f in (default, loose):
        assert abs(f.std() / ref.std() - 1) < 5e-3, (f.std(), ref.std())
        assert abs(f.mean() / ref.mean() - 1) < 5e-3
        assert np.abs(f - ref).max() < 0.1  # N, against an SD of a few N
