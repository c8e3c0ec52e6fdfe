"""solver.busbar_rotation_tolerance: the FE busbar's nodal rotations (and their rates) held to
the deflection error they make, atol / (4/27 l), instead of atol in rad. The lever's value, a
nodal rotation's largest share of the Hermite deflection between two nodes, is checked in
tests/cpp/test_integrator.cpp against the shape functions, and the integrator's division by
it against a run at the scaled atol; here: the settings, that only the FE busbar has levers,
and the car's contact force against a converged reference under both rules."""

import numpy as np
import pytest

from pcsim import _core, simulate, solver
from pcsim.config import ConfigError, load_config_dict

CAR = {"load": {"kind": "vehicle", "speed_kmh": 80, "x0": 5.0}, "busbar": {"n_spans": 4},
       "simulation": {"t_end": 1.0}, "pantograph": {"model": "rigid"}}


def _car(solver_keys, busbar=None):
    r = simulate({**CAR, "busbar": {**CAR["busbar"], **(busbar or {})}, "solver": solver_keys})
    assert r.ok, r.message
    return r.signals["contact_force"][r.time > 0.3], r.stats


def test_settings_reach_the_solver_and_bad_input():
    def lever(keys, multibody):
        return solver.options(keys, multibody=multibody, t_end=1.0,
                              output_interval=1e-3).lever_tolerances
    assert lever({}, True) and lever({}, False)  # 'deflection' for every model
    assert not lever({"busbar_rotation_tolerance": "unit"}, True)
    assert not lever({"busbar_rotation_tolerance": "unit"}, False)
    assert not _core.SolverOptions().lever_tolerances  # the C++ default: atol in rad
    with pytest.raises(ConfigError, match="solver.busbar_rotation_tolerance"):
        load_config_dict({"solver": {"busbar_rotation_tolerance": "rad"}})


def test_the_car_against_a_converged_reference_under_both_rules():
    ref, _ = _car({"max_order": 5, "rtol": 1e-8, "atol": 1e-10,
                   "busbar_rotation_tolerance": "unit"})
    dfl, s_dfl = _car({})  # the default, 'deflection'
    unit, s_unit = _car({"busbar_rotation_tolerance": "unit"})
    # the rule reaches the error test: 13.5x looser rotations on 0.5 m elements change the
    # steps (measured 2 708 against 3 100 steps)
    assert s_dfl["steps"] != s_unit["steps"], (s_dfl["steps"], s_unit["steps"])
    # measured: SD -0.004 % (deflection) and +0.001 % (unit) off, largest differences 0.034
    # and 0.027 N
    for f in (dfl, unit):
        assert abs(f.std() / ref.std() - 1) < 5e-3, (f.std(), ref.std())
        assert abs(f.mean() / ref.mean() - 1) < 5e-3
        assert np.abs(f - ref).max() < 0.1  # N, against an SD of 3.6 N


def test_the_modal_busbar_has_no_levers():
    """The modal form's unknowns are modal coordinates, none a rotation: both rules give the
    same run, step for step."""
    a, sa = _car({"busbar_rotation_tolerance": "deflection"}, {"modal_cutoff_hz": 100.0})
    b, sb = _car({"busbar_rotation_tolerance": "unit"}, {"modal_cutoff_hz": 100.0})
    assert sa["steps"] == sb["steps"] and np.array_equal(a, b)
