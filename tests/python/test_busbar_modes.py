"""The busbar's modal form (busbar.modal_cutoff_hz, pcsim.busbar_modes): modes below a cut-off
plus the static correction at the contact.

Checked against: the closed-form static deflection of a simply supported beam under a point
load (exact at any cut-off with the correction, not without it); the FE busbar itself, with
every mode kept (the modal superposition is then the FE model, so a run must match it to the
solver's tolerance) and with a cut-off (convergence in the cut-off, the correction's share);
and the named errors of the combinations it does not support.
"""

import numpy as np
import pytest

from pcsim import _core, busbar_modes
from pcsim.config import ConfigError, load_config_dict
from pcsim.model import _busbar_params, _values, simulate


def _hermite(xi, l):
    return np.array([1 - 3 * xi**2 + 2 * xi**3, l * (xi - 2 * xi**2 + xi**3),
                     3 * xi**2 - 2 * xi**3, l * (xi**3 - xi**2)])


def _one_span(cutoff, correction=True, n_el=16, L=10.0, EI=1.61e5):
    cfg = load_config_dict({"busbar": {"n_spans": 1, "span_length": L, "elements_per_span": n_el,
                                       "EI": EI, "left_end": "pinned", "right_end": "pinned"},
                            "load": {"speed_kmh": 80.0}})
    p = _busbar_params(_values(cfg)["busbar"])
    return p, busbar_modes.modal_form(p, cutoff, static_correction=correction)


@pytest.mark.independent
@pytest.mark.parametrize("cutoff", [5.0, 60.0, 400.0])
def test_static_deflection_under_a_point_load_is_exact_at_any_cutoff(cutoff):
    """Simply supported 10 m span, load P at x = a (a node): w(a) = P a^2 b^2 / (3 EI L).
    The modal form's w(a) = sum phi_i(a)^2 P / omega_i^2 + R(a) P (the static response of the
    kept modes plus the residual flexibility) must give it to round-off at any cut-off
    (measured 4e-13 with 1, 5 and 12 modes); the kept modes alone fall short (measured 4.3 %,
    0.12 % and 7e-3 % low at a = 3.75 m)."""
    L, EI, P = 10.0, 1.61e5, 58.68
    p, m = _one_span(cutoff)
    n = len(m.omega)
    node_x = np.array(p.node_x)
    e = 5  # a = node 6, the end of element 5
    a = node_x[e + 1]
    b = L - a
    l = node_x[e + 1] - node_x[e]
    N = _hermite(1.0, l)
    free = {d: i for i, d in enumerate(d for d in range(2 * len(node_x)) if d not in (0, 2 * len(node_x) - 2))}
    Phi = np.array(m.shapes).reshape(-1, n)
    phi_a = sum(N[i] * Phi[free[2 * e + i]] for i in range(4))
    G = np.array(m.flexibility).reshape(-1, 4, 4)[e]
    w_modes = P * np.sum(phi_a**2 / np.array(m.omega) ** 2)
    w = w_modes + P * N @ G @ N
    exact = P * a**2 * b**2 / (3 * EI * L)
    assert w == pytest.approx(exact, rel=1e-9)
    assert abs(w_modes / exact - 1) > 5e-5  # the correction is what makes it exact


def _oscillator_cfg(**busbar):
    return load_config_dict({
        "simulation": {"t_end": 0.0, "output_interval": 1e-3},
        "solver": {"rtol": 1e-8, "atol": 1e-10},
        "busbar": {"n_spans": 3, "span_length": 10.0, "elements_per_span": 10,
                   "left_end": "pinned", "right_end": "pinned", **busbar},
        "load": {"kind": "oscillator", "speed_kmh": 80.0, "x0": 0.5},
        "oscillator": {"masses": [10.0, 5.0], "stiffness": [100.0, 5000.0],
                       "damping": [30.0, 20.0], "static_force": [58.68, 0.0]},
        "contact": {"stiffness": 50e3}})


def _stats(r):
    f = r.signals["contact_force"][r.time >= 0.2]
    return np.array([f.mean(), f.std(), f.max(), f.min()])


@pytest.fixture(scope="module")
def fe_run():
    r = simulate(_oscillator_cfg())
    assert r.ok, r.message
    return r


def test_every_mode_kept_is_the_fe_busbar(fe_run):
    """With the cut-off above the FE model's highest frequency the modal form holds every
    mode and no residual flexibility: the same model in other coordinates. The oscillator's
    crossing (rtol 1e-8) must give the FE contact force to about the solver tolerance
    (measured 1.7e-6 of its range; probe deflection 1.0e-7 of its largest value)."""
    cfg = _oscillator_cfg(modal_cutoff_hz=1e6, probes=[15.0])
    p = _busbar_params(_values(cfg)["busbar"])
    assert len(p.modes.omega) == 2 * (3 * 10 + 1) - 2  # every free dof: pinned ends
    assert np.abs(p.modes.flexibility).max() < 1e-12 * np.abs(p.modes.shapes).max() ** 2
    r = simulate(cfg)
    assert r.ok, r.message
    fe = simulate(_oscillator_cfg(probes=[15.0]))
    assert np.allclose(r.time, fe.time)
    f, g = r.signals["contact_force"], fe.signals["contact_force"]
    assert np.abs(f - g).max() < 2e-5 * np.ptp(g)
    w, v = r.signals["busbar_deflection_0"], fe.signals["busbar_deflection_0"]
    assert np.abs(w - v).max() < 2e-5 * np.abs(v).max()
    assert r.stats["n_unknowns"] == fe.stats["n_unknowns"] + 1  # + the contact force unknown


def test_modal_form_converges_to_the_fe_busbar_and_the_correction_matters(fe_run, monkeypatch):
    """The contact force's mean, SD, max and min (3 spans, 80 km/h, rtol 1e-8) with the modes
    up to 30, 100 and 200 Hz (9, 18, 27 of the FE model's 60) against the FE busbar: worst
    measured 0.067 %, 0.0049 %, 0.0010 %. Without the static correction 0.73 % at 30 Hz and
    0.60 % at 100 Hz: the correction, not the modes, carries the contact's local
    compliance."""
    ref = _stats(fe_run)
    err = {}
    for cutoff in (30.0, 100.0, 200.0):
        r = simulate(_oscillator_cfg(modal_cutoff_hz=cutoff))
        assert r.ok, r.message
        err[cutoff] = np.abs(_stats(r) / ref - 1).max()
    assert err[30.0] < 2e-3 and err[100.0] < 2e-4 and err[200.0] < 1e-4, err
    real = busbar_modes.modal_form
    monkeypatch.setattr(busbar_modes, "modal_form",
                        lambda p, c, static_correction=True: real(p, c, static_correction=False))
    for cutoff, factor in ((30.0, 5), (100.0, 30)):
        r = simulate(_oscillator_cfg(modal_cutoff_hz=cutoff))
        assert r.ok, r.message
        uncorrected = np.abs(_stats(r) / ref - 1).max()
        assert uncorrected > factor * err[cutoff], (cutoff, uncorrected, err)


def test_static_contact_force_of_the_car_pantograph_matches_the_fe_busbar():
    """The multibody strip's contact force is an unknown with the row F = k (d - R F): the
    static preload calibration on the modal busbar (any cut-off) must find the FE busbar's
    static force at the strip's start (the static deflection is exact at any cut-off)."""
    base = {"load": {"kind": "pantograph", "speed_kmh": 40.0, "x0": 5.0},
            "busbar": {"n_spans": 2, "elements_per_span": 10}, "simulation": {"t_end": 0.01},
            "pantograph": {"model": "rigid"}}
    from pcsim.model import static_contact_force
    fe = static_contact_force(load_config_dict(base), 400.0)[0]
    for cutoff in (20.0, 300.0):
        cfg = load_config_dict({**base, "busbar": {**base["busbar"], "modal_cutoff_hz": cutoff}})
        assert static_contact_force(cfg, 400.0)[0] == pytest.approx(fe, rel=1e-9)


@pytest.mark.parametrize("extra, field", [
    ({"contact": {"damping": 10.0}}, "busbar.modal_cutoff_hz"),
    ({"track_beam": {"model": "flexible"}, "load": {"kind": "vehicle"}}, "busbar.modal_cutoff_hz"),
    ({"busbar": {"modal_cutoff_hz": -1.0}}, "busbar.modal_cutoff_hz"),
])
def test_unsupported_combinations_name_the_field(extra, field):
    d = {"busbar": {"n_spans": 6, "modal_cutoff_hz": 100.0}, "load": {"speed_kmh": 80.0}}
    for k, v in extra.items():
        d[k] = {**d.get(k, {}), **v}
    with pytest.raises(ConfigError) as info:
        load_config_dict(d)
    assert field in str(info.value)


def test_a_cutoff_below_the_lowest_mode_is_a_named_error():
    cfg = load_config_dict({"busbar": {"n_spans": 2, "modal_cutoff_hz": 0.5},
                            "load": {"speed_kmh": 80.0}, "simulation": {"t_end": 0.1}})
    with pytest.raises(ValueError, match=r"busbar.modal_cutoff_hz: no mode of the busbar below 0.5 Hz"):
        simulate(cfg)


def test_core_refuses_inconsistent_mode_tables():
    cfg = load_config_dict({"busbar": {"n_spans": 1, "elements_per_span": 4},
                            "load": {"speed_kmh": 80.0}})
    p = _busbar_params(_values(cfg)["busbar"])
    m = busbar_modes.modal_form(p, 1e6)
    m.flexibility = m.flexibility[:-1]
    p.modes = m
    with pytest.raises(ValueError, match="busbar modes: expected"):
        _core.Model().add_busbar("b", p)
    m = busbar_modes.modal_form(p, 1e6)
    m.omega = [-1.0] + list(m.omega[1:])
    p.modes = m
    with pytest.raises(ValueError, match="mode 1: omega must be > 0"):
        _core.Model().add_busbar("b", p)


def test_extreme_cutoffs_keep_every_mode_or_name_the_field():
    """A cut-off above every mode (up to the largest float) keeps them all; a failure of the
    modal form's computation on an absurd busbar is a ConfigError naming the field, never
    another exception (a cut-off of 1e300 Hz once overflowed omega^2 into an OverflowError)."""
    import pcsim
    base = {"busbar": {"n_spans": 1, "elements_per_span": 4}, "load": {"speed_kmh": 80.0},
            "simulation": {"t_end": 0.01}}
    for cutoff in (1e6, 1e300, 1.7976931348623157e308):
        cfg = load_config_dict({**base, "busbar": {**base["busbar"], "modal_cutoff_hz": cutoff}})
        p = _busbar_params(_values(cfg)["busbar"])
        assert len(p.modes.omega) == 2 * 5  # free ends: every dof
        assert pcsim.simulate(cfg).ok
    bad = {**base, "busbar": {**base["busbar"], "modal_cutoff_hz": 100.0, "EI": 1e300}}
    with pytest.raises(ConfigError) as info:
        pcsim.simulate(bad)
    assert info.value.errors[0][0] == "busbar.modal_cutoff_hz"


@pytest.mark.independent
def test_lanczos_modes_of_a_long_window_are_lapacks():
    """Above 800 dofs the modes come from shift-invert Lanczos, its block sized by the
    inertia count of K - omega_c^2 M. On a 12-span window (960 elements, 1 922 dofs; its
    static ends in K) both must agree with LAPACK's dense generalized eigensolver: the same
    count below 30 and 100 Hz, the same subspace, and the eigenvalues within 1e-6 (measured
    1.6e-7: the dense solver's own round-off on the lowest modes, whose relative residuals
    |K v - lambda M v| / |K v| are 2.2e-7 against Lanczos' 3e-9, checked below 1e-8)."""
    import scipy.linalg
    cfg = load_config_dict({"busbar": {"n_spans": 40, "window_spans": 12,
                                       "elements_per_span": 80},
                            "load": {"speed_kmh": 80.0}})
    p = _busbar_params(_values(cfg)["busbar"], {"x0": 0.5, "speed": 80 / 3.6})
    K, M, _, _, beam = busbar_modes.fe_matrices(p)
    assert K.shape[0] > busbar_modes._LANCZOS_FROM
    Kd, Md = K.toarray(), M.toarray()
    for cutoff in (30.0, 100.0):
        limit = (2 * np.pi * cutoff) ** 2
        wd, Vd = scipy.linalg.eigh(Kd, Md, subset_by_value=(-np.inf, limit))
        assert busbar_modes._count_below(K, M, limit) == len(wd)
        w2, V = busbar_modes._modes_below(K, M, 2 * np.pi * cutoff)
        assert len(w2) == len(wd) > 10
        assert np.abs(w2 / wd - 1).max() < 1e-6
        s = np.linalg.svd(Vd.T @ (M @ V), compute_uv=False)
        assert np.abs(s - 1).max() < 1e-8
        R = K @ V - (M @ V) * w2
        assert (np.linalg.norm(R, axis=0) / np.linalg.norm(K @ V, axis=0)).max() < 1e-8
        # the same bit for bit when computed again (ARPACK's starting vector is fixed; with its
        # random one a window's crossing took 34 542 to 34 869 steps from run to run)
        w2b, Vb = busbar_modes._modes_below(K, M, 2 * np.pi * cutoff)
        assert np.array_equal(w2, w2b) and np.array_equal(V, Vb)


@pytest.mark.independent
def test_the_banded_inverse_is_the_dense_inverse():
    """The residual flexibility reads each element's block of K^-1 from its band, computed
    by the Takahashi recurrence on the banded Cholesky factor: against numpy's dense inverse
    on a busbar's K (4 spans, supports and pinned ends: half-bandwidth 3) and on a random
    symmetric positive definite matrix of half-bandwidth 5, every entry within the band."""
    import scipy.sparse as sp
    cfg = load_config_dict({"busbar": {"n_spans": 4, "elements_per_span": 8},
                            "load": {"speed_kmh": 80.0}})
    K = busbar_modes.fe_matrices(_busbar_params(_values(cfg)["busbar"]))[0]
    rng = np.random.default_rng(7)
    n, u = 60, 5
    A = np.zeros((n, n))
    for d in range(u + 1):
        v = rng.standard_normal(n - d)
        A += np.diag(v, d) + (np.diag(v, -d) if d else 0)
    A += (np.abs(A).sum(axis=1).max() + 1.0) * np.eye(n)  # diagonally dominant: SPD
    for M, bw in ((K, 3), (sp.csc_matrix(A), u)):
        chol = busbar_modes._BandedCholesky(M)
        assert chol.u == bw
        Zd = np.linalg.inv(M.toarray())
        Z = chol.inverse_band()
        for d in range(bw + 1):
            want = np.diagonal(Zd, -d)
            assert np.abs(Z[d, : M.shape[0] - d] - want).max() < 1e-10 * np.abs(Zd).max(), d
        b = rng.standard_normal(M.shape[0])
        assert np.abs(chol.solve(b) - Zd @ b).max() < 1e-10 * np.abs(Zd @ b).max()
