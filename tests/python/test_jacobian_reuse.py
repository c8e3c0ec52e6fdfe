"""Jacobian reuse (SolverOptions.jacobian_reuse_steps, the multibody models' default 1 000): a
linear setup re-forms dF/dy + cj dF/dy' from partials kept since an earlier step. Checked
here: the iteration matrix the model assembles is affine in cj (what the re-forming relies
on); on the car the reused matrices keep Newton converging (no convergence failure, few
iterations per step: a wrong re-forming, e.g. the cj term dropped or of the wrong sign, makes
Newton fail and every setup evaluate anew), and the contact force is that of fresh
Jacobians to within Newton's tolerance."""

import numpy as np
import pytest

from fe_cases import assert_jacobian_matches_central_differences
from pcsim import _core
from pcsim.config import load_config_dict
from pcsim.model import build_model, calibrate_preload, simulate, solver_options

CAR = {"load": {"kind": "vehicle", "speed_kmh": 80, "x0": 5.0}, "busbar": {"n_spans": 4},
       "simulation": {"t_end": 1.0}, "pantograph": {"model": "rigid"}}


def test_iteration_matrix_is_affine_in_cj():
    cfg = load_config_dict(CAR)
    calib = calibrate_preload(cfg)
    model = build_model(cfg, preload=calib["preload"], track=calib["track"])
    model.finalize()
    rng = np.random.default_rng(3)
    y = np.asarray(calib["state"]) + 1e-4 * rng.standard_normal(model.size)
    yp = 1e-2 * rng.standard_normal(model.size)
    J0, J1 = (np.asarray(model.jacobian(0.1, y, yp, c)[0]) for c in (0.0, 1.0))
    for cj in (37.0, 2.5e3, 1.3e5):  # the same pattern: compare the stored values
        Jc = np.asarray(model.jacobian(0.1, y, yp, cj)[0])
        scale = np.abs(Jc).max()
        assert np.abs(Jc - (J0 + cj * (J1 - J0))).max() < 1e-12 * scale, cj
    assert np.abs(J1 - J0).max() > 0  # dF/dy' is there to be scaled


def _run(reuse):
    cfg = load_config_dict(CAR)
    o = solver_options(cfg)
    assert o.jacobian_reuse_steps == 1000  # the multibody default
    o.jacobian_reuse_steps = reuse
    # IDA's own step hold: many setups for the reuse to act on (with solver.step_hold's 0.7
    # they are half as many)
    o.step_hold_min = 1.0
    r = simulate(cfg, options=o)
    assert r.ok, r.message
    return r


def test_reused_jacobians_keep_newton_converging_and_the_result():
    fresh, reused = _run(0), _run(1000)
    sf, sr = fresh.stats, reused.stats
    assert sf["jacobian_fresh"] == sf["jacobian_evals"]
    assert sr["nonlinear_failures"] == 0
    assert sr["jacobian_fresh"] < sr["jacobian_evals"] / 3, sr
    assert sr["nonlinear_iterations"] / sr["steps"] < 1.1 * sf["nonlinear_iterations"] / sf["steps"]
    f0, f1 = fresh.signals["contact_force"], reused.signals["contact_force"]
    keep = fresh.time > 0.3
    assert abs(f1[keep].std() / f0[keep].std() - 1) < 1e-3
    assert np.abs(f1 - f0).max() < 0.01  # N, against an SD of about 5 N


def test_negative_reuse_is_refused():
    o = _core.SolverOptions()
    o.jacobian_reuse_steps = -1
    with pytest.raises(ValueError, match="jacobian_reuse_steps"):
        _core.Integrator(_core.Model(), o)


def test_car_jacobian_pattern_is_the_structural_one_and_complete():
    """The multibody bodies', joints' and forces' Jacobian pattern holds their structural
    nonzeros only (found once by probing their automatic differentiation; a full block per
    element made KLU factor the half that are identically zero), and nothing is missing: the
    car with the rigid-flexible pantograph, at a moving state off equilibrium, against central
    differences of its residual, every entry of the dense matrix. Of its body's velocities a
    body's kinematic row x' - v_x + (Phi_q^T mu)_x = 0 holds v_x alone (with full blocks, all
    6 + modes of them)."""
    import scipy.sparse as sp

    cfg = load_config_dict({**CAR, "pantograph": {"model": "rigid-flexible"},
                            "busbar": {"n_spans": 3}})
    calib = calibrate_preload(cfg)
    model = build_model(cfg, preload=calib["preload"], track=calib["track"])
    model.finalize()
    n = model.size
    rng = np.random.default_rng(5)
    y = np.asarray(calib["state"]) + 1e-4 * rng.standard_normal(n)
    yp = 1e-2 * rng.standard_normal(n)
    t, cj = 0.21, 300.0
    Jc = assert_jacobian_matches_central_differences(model, t, y, yp, cj)
    P = sp.csc_matrix((np.ones_like(Jc.data), Jc.indices, Jc.indptr), shape=(n, n)).tocsr()
    for mbs in model.multibody_systems():
        for b in range(mbs.n_bodies):
            q, u = mbs.q_index(b), mbs.u_index(b)
            rates = range(u, u + 6 + mbs.n_modes(b))
            for k in range(3):
                cols = P.indices[P.indptr[q + k]:P.indptr[q + k + 1]]
                assert [c for c in cols if c in rates] == [u + k], (b, k, cols)
