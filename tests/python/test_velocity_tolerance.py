"""solver.velocity_tolerance_hz and solver.modal_velocity_tolerance_hz: velocity-level unknowns
held to atol x 2 pi f, a flexible body's modal rates with their own f. The keys reach the
integrator's atol_rate and atol_rate_modal, bad values are errors naming the key, the modal
key acts on the modal rates only (none in the rigid pantograph), and the car's contact force
stays at a converged reference's with 100 Hz and with a 10x looser velocity test, which takes
fewer steps (it binds on the content above f only)."""

import math

import numpy as np
import pytest

from pcsim import _core, simulate, solver
from pcsim.config import ConfigError, load_config_dict

CAR = {"load": {"kind": "vehicle", "speed_kmh": 80, "x0": 5.0}, "busbar": {"n_spans": 4},
       "simulation": {"t_end": 1.0}, "pantograph": {"model": "rigid-flexible"}}


def _car(solver_keys, model="rigid-flexible"):
    r = simulate({**CAR, "pantograph": {"model": model}, "solver": solver_keys})
    assert r.ok, r.message
    return r.signals["contact_force"][r.time > 0.3], r.stats


def test_the_keys_reach_the_solver_and_bad_values_name_them():
    def opts(keys, multibody):
        return solver.options(keys, multibody=multibody, t_end=1.0, output_interval=1e-3)
    for mb in (True, False):
        o = opts({}, mb)
        assert o.atol_rate == pytest.approx(2 * math.pi * 100.0, rel=1e-15)
        assert o.atol_rate_modal == pytest.approx(2 * math.pi * 100.0, rel=1e-15)
        o = opts({"velocity_tolerance_hz": 1000.0, "modal_velocity_tolerance_hz": 300.0}, mb)
        assert o.atol_rate == pytest.approx(2 * math.pi * 1000.0, rel=1e-15)
        assert o.atol_rate_modal == pytest.approx(2 * math.pi * 300.0, rel=1e-15)
    core = _core.SolverOptions()
    assert core.atol_rate == core.atol_rate_modal == pytest.approx(2 * math.pi * 100.0)
    for key in ("velocity_tolerance_hz", "modal_velocity_tolerance_hz"):
        for bad in (0.0, -100.0, float("nan"), 2e6, "fast"):
            with pytest.raises(ConfigError, match=f"solver.{key}"):
                load_config_dict({"solver": {key: bad}})
    o = _core.SolverOptions()
    o.atol_rate_modal = 0.0
    with pytest.raises(ValueError, match="solver.atol_rate_modal"):
        _core.Integrator(_core.Model(), o)


def test_the_modal_key_acts_on_the_flexible_links_modal_rates_only():
    """The rigid pantograph has no modal rates: the same run bit for bit under either modal
    rate; the rigid-flexible one's links have them, and their test changes its steps."""
    a, sa = _car({"modal_velocity_tolerance_hz": 100.0}, model="rigid")
    b, sb = _car({"modal_velocity_tolerance_hz": 1000.0}, model="rigid")
    assert sa["steps"] == sb["steps"] and np.array_equal(a, b)
    _, sc = _car({"modal_velocity_tolerance_hz": 100.0})
    _, sd = _car({"modal_velocity_tolerance_hz": 1000.0})
    assert sc["steps"] != sd["steps"], (sc["steps"], sd["steps"])  # measured 3 736, 3 527


@pytest.mark.self_check
def test_the_car_against_a_converged_reference_at_100_and_1000_hz():
    ref, _ = _car({"max_order": 5, "rtol": 1e-8, "atol": 1e-10})
    at_100, s_100 = _car({})
    loose, s_loose = _car({"velocity_tolerance_hz": 1000.0})
    # the velocity test sets steps at 80 km/h: 10x looser, fewer steps (the study's car on
    # 6 spans 9 877 -> 5 654, README, Performance; here measured 3 736 -> 2 321)
    assert s_loose["steps"] < 0.9 * s_100["steps"], (s_loose["steps"], s_100["steps"])
    # measured: SD -0.003 % and -0.007 % off, largest differences 0.019 and 0.051 N
    for f in (at_100, loose):
        assert abs(f.std() / ref.std() - 1) < 5e-3, (f.std(), ref.std())
        assert abs(f.mean() / ref.mean() - 1) < 5e-3
        assert np.abs(f - ref).max() < 0.1  # N, against an SD of a few N
