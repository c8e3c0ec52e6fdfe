"""The busbar's modal form in a travelling window (busbar.modal_cutoff_hz with
busbar.window_spans; cpp/include/pcsim/busbar/busbar.hpp, BusbarModes).

The window's modes are computed once, with both static ends at full length; the core keeps
the window's static rest w_s on its brackets (solved at every shift), the absorbing layers as
Phi^T C_layer Phi while they are on, the static ends' changes near the line's ends as
Phi^T dS Phi, and projects the shifted nodal state onto the modes. Checked against the FE
window: with every mode kept the two are the same model in other coordinates, so they must
agree to the solver's tolerance through every shift, the line's start and its end; with the
modes below 100 Hz the contact force must stay within a few hundredths of a newton of it,
which it does not without the end attachments (the static response to loads at the window's
end nodes, kept quasi-static).
"""

import numpy as np
import pytest

from pcsim import _core, busbar_modes
from pcsim.config import load_config, load_config_dict
from pcsim.model import _busbar_params, _values, simulate


def _cfg(cutoff, **busbar):
    return load_config_dict({
        "simulation": {"t_end": busbar.pop("t_end", 6.0), "output_interval": 1e-3},
        "solver": busbar.pop("solver", {}),
        "busbar": {"n_spans": 16, "span_length": 10.0, "elements_per_span": 8,
                   "left_end": "pinned", "right_end": "pinned", "window_spans": 10,
                   "window_static_end_spans": 3, "modal_cutoff_hz": cutoff, **busbar},
        "load": {"kind": "oscillator", "speed_kmh": 80.0, "x0": 0.5},
        "oscillator": {"masses": [10.0, 5.0], "stiffness": [100.0, 5000.0],
                       "damping": [30.0, 20.0], "static_force": [58.68, 0.0]},
        "contact": {"stiffness": 50e3}})


def _run(cfg):
    r = simulate(cfg)
    assert r.ok, r.message
    return r


@pytest.mark.self_check
def test_every_mode_kept_in_a_window_is_the_fe_window():
    """16 spans, a 10-span window from the line's start to its end (6 shifts): the back
    static end grows from none to its 3 spans over the first shifts, the layers switch on
    behind and off ahead at the last shift, and the front static end shortens to nothing.
    With every mode kept (cut-off above the highest) every one of those changes enters the
    modal form as a projection, exact only if it has the FE form's sign and size: the contact
    force must match the FE window's to the solver's tolerance (rtol 1e-8; measured 1.3e-5 N,
    of 50 N peak to peak) and the probes' deflections (measured 6e-11 m, of 3e-3 m)."""
    tight = {"rtol": 1e-8, "atol": 1e-11}
    probes = [40.0, 85.0, 150.0]
    clamps = {"support_mass": 1.5}  # in the mass matrix the projection uses
    fe = _run(_cfg(0.0, solver=tight, probes=probes, **clamps))
    m = _run(_cfg(1e200, solver=tight, probes=probes, **clamps))
    assert fe.stats["scheduled_events"] == m.stats["scheduled_events"] == 6
    p = _busbar_params(_values(_cfg(1e200))["busbar"], {"x0": 0.5, "speed": 80 / 3.6})
    assert len(p.modes.omega) == 2 * (10 * 8 + 1) - 2 and p.modes.quasi_static == 0
    f, g = m.signals["contact_force"], fe.signals["contact_force"]
    assert np.allclose(m.time, fe.time)
    assert np.abs(f - g).max() < 2e-6 * np.ptp(g)
    names = [f"busbar_deflection_{k}" for k in range(len(probes))]
    scale = max(np.nanmax(np.abs(fe.signals[k])) for k in names)
    for k in names:
        w, v = m.signals[k], fe.signals[k]
        assert np.array_equal(np.isnan(w), np.isnan(v))  # NaN while the window is elsewhere
        ok = ~np.isnan(v)
        assert np.abs(w[ok] - v[ok]).max() < 1e-6 * scale, (k, np.abs(w[ok] - v[ok]).max(), scale)


def _default_mesh(cutoff):
    # the default mesh (40 elements per span) and window settings, 14-span window on 30 spans
    # (rtol 1e-7, atol 1e-10: at the defaults each form's own solver error, about 0.05 % in
    # the extremes, is what would be compared)
    return _cfg(cutoff, n_spans=30, elements_per_span=40, window_spans=14,
                window_static_end_spans=6, t_end=10.0, solver={"rtol": 1e-7, "atol": 1e-10})


@pytest.fixture(scope="module")
def fe_window():
    return _run(_default_mesh(0.0))


def _worst(r, ref):
    f, g = r.signals["contact_force"], ref.signals["contact_force"]
    keep = ref.time >= 0.5
    a = np.array([f[keep].mean(), f[keep].std(), f[keep].max(), f[keep].min()])
    b = np.array([g[keep].mean(), g[keep].std(), g[keep].max(), g[keep].min()])
    return np.abs(f - g).max(), np.abs(a / b - 1).max()


def test_the_modes_below_100_hz_in_a_window_match_the_fe_window(fe_window):
    """The default mesh and window (14 spans, static ends of 6, 3-span layers), 10 s from the
    line's start to its end (16 shifts): the modes below 100 Hz (84 and the 2 end attachments)
    against the FE window. Measured: the contact force within 0.0035 N (of 50 N peak to peak),
    mean, SD, max and min within 0.009 %."""
    r = _run(_default_mesh(100.0))
    assert r.stats["scheduled_events"] == fe_window.stats["scheduled_events"] == 16
    df, ds = _worst(r, fe_window)
    assert df < 0.01 and ds < 3e-4, (df, ds)


def test_without_the_end_attachments_the_line_start_is_wrong(fe_window, monkeypatch):
    """The same run with the modes alone: near the line's start the window has no static
    end behind it, and that change, projected on the modes, misses its static response: the
    contact force is then off by about 2 N (measured 2.1 N), so the attachments are what the
    agreement above rests on."""
    monkeypatch.setattr(busbar_modes, "_with_end_attachments",
                        lambda K, M, w2, Phi, beam, chol: (w2, Phi, 0))
    busbar_modes._CACHE.clear()
    try:
        r = _run(_default_mesh(100.0))
    finally:
        busbar_modes._CACHE.clear()
    df, _ = _worst(r, fe_window)
    assert df > 1.0, df


def test_the_core_refuses_a_quasi_static_count_beyond_the_modes():
    p = _busbar_params(_values(_cfg(100.0))["busbar"], {"x0": 0.5, "speed": 80 / 3.6})
    assert p.modes.quasi_static == 2  # pinned window ends: one rotation each
    m = p.modes
    m.quasi_static = len(m.omega) + 1
    p.modes = m
    with pytest.raises(ValueError, match="busbar modes: quasi_static must be in"):
        _core.Model().add_busbar("b", p)


@pytest.mark.parametrize("busbar", [{}, {"window_spans": 0, "support_damping": 1e4}],
                         ids=["window-layers", "whole-line-support-dampers"])
def test_the_sparse_iteration_matrix_moves_newton_not_the_solution(busbar):
    """busbar.modal_jacobian = 'sparse' (the default) leaves the dense couplings between
    dynamic modes out of Newton's iteration matrix: the window's layers (and its static ends'
    changes at the line's start), or discrete support dampers on the whole line. The residual
    keeps them, so the contact force must be the exact Newton's ('full') to the solver's
    tolerance (measured: 7e-5 and 4e-5 N at worst, statistics within 5e-7 relative), with
    about as many Newton iterations per step (measured 1.68 against 1.87, 1.577 against
    1.574) and far fewer nonzeros in the LU factors (692 against 7 664, 730 against 32 950). Were the couplings left out of the residual too, the layers would
    not absorb and the dampers not damp: the force would move by far more (the FE window
    test above rests on the same residual)."""
    sparse = _run(_default_mesh(100.0).with_overrides(
        {f"busbar.{k}": v for k, v in busbar.items()}))
    full = _run(_default_mesh(100.0).with_overrides(
        {"busbar.modal_jacobian": "full", **{f"busbar.{k}": v for k, v in busbar.items()}}))
    df, ds = _worst(sparse, full)
    assert df < 1e-3 and ds < 1e-5, (df, ds)
    assert sparse.stats["lu_nnz"] < full.stats["lu_nnz"] / 5
    nli = sparse.stats["nonlinear_iterations"] / sparse.stats["steps"]
    assert nli < 1.05 * full.stats["nonlinear_iterations"] / full.stats["steps"]
    assert sparse.stats["nonlinear_failures"] <= full.stats["nonlinear_failures"] + 2


def test_under_the_car_the_modal_window_is_the_fe_window(request):
    """The car (rigid-flexible pantograph, 80 km/h) mid 2 km line, 4 s, in the verified
    60-span window (CAR_WINDOW): the modal form below 50 Hz (about 220 modes with the
    window's end vectors, the layers' dense Phi^T C Phi in the residual, left out of Newton's matrix
    between dynamic modes: busbar.modal_jacobian = 'sparse') against the FE window. The car's
    multibody Newton with that matrix must converge as with the FE form's exact one, and the
    contact force must be the FE window's within the two runs' own solver errors (each about
    0.04 % against converged references on the full crossing, README, Performance).
    Measured: mean, SD, max, min within 1.2e-4 relative (SD), the force within 0.031 N of
    31 N peak to peak; 1.008 Newton iterations per step."""
    base = load_config(request.config.rootpath / "examples" / "oscillator_multispan.toml")
    base = base.with_overrides({
        "busbar.n_spans": 200, "busbar.probes": [], "load.x0": 1000.0, "load.speed_kmh": 80.0,
        "simulation.t_end": 4.0, "load.kind": "vehicle", "pantograph.model": "rigid-flexible",
        "track.seed": 1, "busbar.window_spans": 60, "busbar.window_lag_spans": 24,
        "busbar.window_sponge_spans": 10, "busbar.window_sponge_damping": 25.0})
    fe = _run(base)
    modal = _run(base.with_overrides({"busbar.modal_cutoff_hz": 50.0}))
    assert modal.stats["scheduled_events"] == fe.stats["scheduled_events"] >= 6
    assert modal.stats["n_unknowns"] < 0.1 * fe.stats["n_unknowns"]
    assert modal.stats["nonlinear_iterations"] < 1.05 * modal.stats["steps"]
    a = fe.signals["contact_force"][fe.time >= 1.0]
    b = modal.signals["contact_force"][modal.time >= 1.0]
    worst = max(abs(s(b) / s(a) - 1) for s in (np.mean, np.std, np.max, np.min))
    assert worst < 5e-4, worst
    assert np.abs(b - a).max() < 0.1, np.abs(b - a).max()
