"""The busbar window that travels with the load (busbar.window_spans > 0): scheduled events
re-index the busbar state without a jump, the run is identical to the same-length full busbar
until the first shift, and a non-periodic busbar is refused. Without absorbing layers its
accuracy against the whole busbar is a few per cent in the contact-force SD (waves reflected
by the window's ends). With them (the default) the result converges with the window length:
the window then stands for a busbar without end reflections, which the whole, lightly damped
finite busbar is not: its own SD changes by a few per cent with its length (measured below),
the scale of the window's difference from it quoted in the README.
"""

import numpy as np
import pytest

import pcsim
from pcsim import _core
from pcsim.config import load_config

from fe_cases import assert_jacobian_matches_central_differences, beam_params, uniform_nodes


@pytest.fixture(scope="module")
def runs(request):
    cfg = load_config(request.config.rootpath / "examples" / "oscillator_multispan.toml")
    base = cfg.with_overrides({"busbar.probes": [], "simulation.t_end": 3.0})
    full20 = pcsim.simulate(base.with_overrides({"busbar.n_spans": 20}))
    full19 = pcsim.simulate(base.with_overrides({"busbar.n_spans": 19}))
    win = pcsim.simulate(base.with_overrides({"busbar.n_spans": 20, "busbar.window_spans": 19,
                                              "busbar.window_lag_spans": 3,
                                              "busbar.window_sponge_damping": 0.0,
                                              "busbar.window_static_end_spans": 0}))
    for r in (full20, full19, win):
        assert r.ok, r.message
    return full20, full19, win


@pytest.mark.self_check
def test_identical_to_the_window_length_busbar_before_the_first_shift(runs):
    full20, full19, win = runs
    t_shift = (30.0 + 10.0 - 0.5) / (80 / 3.6)  # load 3 spans + 1 shift past the start
    assert win.stats["scheduled_events"] == 1
    before = win.time < t_shift - 0.05  # IDA shortens the last steps before the stop time
    assert np.array_equal(win.signals["contact_force"][before],
                          full19.signals["contact_force"][before])


@pytest.mark.self_check
def test_no_jump_at_the_shift(runs):
    full20, full19, win = runs
    t_shift = (30.0 + 10.0 - 0.5) / (80 / 3.6)
    i = np.searchsorted(win.time, t_shift)
    f = win.signals["contact_force"]
    step = np.abs(np.diff(f[i - 5:i + 5])).max()
    typical = np.abs(np.diff(full19.signals["contact_force"][i - 5:i + 5])).max()
    assert step < 1.5 * typical  # the shift adds no visible step to the history


@pytest.mark.self_check
def test_accuracy_against_the_whole_busbar(runs):
    full20, _, win = runs
    a = full20.signals["contact_force"][full20.time > 0.5]
    b = win.signals["contact_force"][win.time > 0.5]
    for q in (np.mean, np.max, np.min):
        assert q(b) == pytest.approx(q(a), rel=2e-3)  # measured: 1.1e-3 (mean)
    assert np.std(b) == pytest.approx(np.std(a), rel=0.05)


def _force_stats(r, t_from):
    f = r.signals["contact_force"][r.time >= t_from]
    return np.array([f.mean(), f.std(), f.max(), f.min()])


@pytest.fixture(scope="module")
def window_lengths(request):
    """A 400 m crossing in a 12- and a 16-span window, with and without absorbing layers."""
    cfg = load_config(request.config.rootpath / "examples" / "oscillator_multispan.toml")
    base = cfg.with_overrides({"busbar.probes": [], "busbar.n_spans": 40})
    out = {}
    for damping in (200.0, 0.0):
        for w, lag in ((12, 5), (16, 7)):
            r = pcsim.simulate(base.with_overrides({
                "busbar.window_spans": w, "busbar.window_lag_spans": lag,
                "busbar.window_sponge_spans": 3, "busbar.window_sponge_damping": damping}))
            assert r.ok, r.message
            out[damping, w] = r
    return out


@pytest.mark.self_check
def test_absorbing_layers_make_the_result_independent_of_the_window_length(window_lengths):
    # after the entry transient (t >= 6 s): measured SD 0.36 % apart with the layers,
    # 1.6 % without; max and min 1.0-1.1 % with, 1.7-1.9 % without
    t_from = 6.0
    rel = {d: np.abs(_force_stats(window_lengths[d, 12], t_from) /
                     _force_stats(window_lengths[d, 16], t_from) - 1) for d in (200.0, 0.0)}
    assert rel[200.0][0] < 1e-3 and rel[200.0][1] < 6e-3
    assert rel[200.0][1] * 3 < rel[0.0][1]  # the layers, not luck, make the SD agree
    assert max(rel[200.0][2:]) < 1.5e-2


@pytest.mark.self_check
def test_absorbing_layers_keep_the_mean_and_cost_less(window_lengths):
    for w in (12, 16):
        a, b = window_lengths[200.0, w], window_lengths[0.0, w]
        assert _force_stats(a, 0.5)[0] == pytest.approx(_force_stats(b, 0.5)[0], rel=1e-3)
        assert a.stats["scheduled_events"] == b.stats["scheduled_events"] > 20
        # quiet window ends: the restarts after the shifts need fewer steps (measured 0.6x)
        assert a.stats["steps"] < 0.85 * b.stats["steps"]


def test_the_whole_busbar_reverberates(request):
    """Why a window cannot match a whole busbar closely on this lightly damped default: the
    whole busbar's contact-force SD over t = 3-8 s depends on where its far ends are (waves
    reflected there come back). Measured: 200 m 7.474 N, 300 m 7.690 N (2.9 %)."""
    cfg = load_config(request.config.rootpath / "examples" / "oscillator_multispan.toml")
    base = cfg.with_overrides({"busbar.probes": [], "simulation.t_end": 8.0})
    sd = []
    for n in (20, 30):
        r = pcsim.simulate(base.with_overrides({"busbar.n_spans": n}))
        assert r.ok, r.message
        sd.append(_force_stats(r, 3.0)[1])
    assert abs(sd[1] / sd[0] - 1) > 0.01


def test_layers_must_leave_room_for_the_load(request):
    from pcsim.config import ConfigError
    cfg = load_config(request.config.rootpath / "examples" / "oscillator_multispan.toml")
    with pytest.raises(ConfigError, match="busbar.window_lag_spans"):
        cfg.with_overrides({"busbar.n_spans": 40, "busbar.window_spans": 12,
                            "busbar.window_lag_spans": 2})
    with pytest.raises(ConfigError, match="busbar.window_spans"):
        cfg.with_overrides({"busbar.n_spans": 40, "busbar.window_spans": 10,
                            "busbar.window_lag_spans": 7})


def test_non_periodic_busbar_is_refused():
    p = beam_params(uniform_nodes(40.0, 16), 1.61e5, 7.2,
                    supports=[dict(x=0.0, stiffness=1e7), dict(x=10.0, stiffness=2e7),
                              dict(x=20.0, stiffness=1e7), dict(x=30.0, stiffness=1e7),
                              dict(x=40.0, stiffness=1e7)])
    w = _core.BusbarWindow()
    w.enabled, w.speed, w.shift_length, w.lag, w.max_shifts = True, 20.0, 10.0, 10.0, 3
    p.window = w
    with pytest.raises(ValueError, match="periodic"):
        _core.Model().add_busbar("b", p)


def test_the_10km_window_example_runs(request):
    cfg = load_config(request.config.rootpath / "examples" / "oscillator_10km_window.toml")
    r = pcsim.simulate(cfg.with_overrides({"simulation.t_end": 6.0}))
    assert r.ok, r.message
    assert r.stats["n_unknowns"] == 2 * (14 * 40 * 2) + 4  # the window's dofs, not 10 km's
    assert r.stats["scheduled_events"] >= 5  # shifted along the line
    f = r.signals["contact_force"][r.time > 0.5]
    assert f.min() > 0 and abs(f.mean() / 58.68 - 1) < 0.05


def _harmonic_window_response(f_hz, sponge_damping):
    """Steady-state deflection of a 14-span window (its layers at both ends active, the window
    far from the line's ends) under a unit harmonic point force at x = 500 m, from the model's
    exact Jacobian: (dF/dy + i w dF/dy') Y = unit load on the force row. A nearly free beam
    (support springs 1e-3 N/m) without Rayleigh damping, so that the infinite beam's closed
    form is the answer."""
    import scipy.sparse as sps
    import scipy.sparse.linalg as spsl

    from pcsim import model as M
    from pcsim.config import load_config_dict

    cfg = load_config_dict({"busbar": {"n_spans": 100, "window_spans": 14,
                                       "window_sponge_spans": 3,
                                       "window_sponge_damping": sponge_damping,
                                       "support_stiffness": 1e-3, "rayleigh_beta": 0.0},
                            "load": {"kind": "moving_force", "speed": 10.0, "force": 0.0,
                                     "x0": 500.0}})
    model = M.build_model(cfg)
    model.finalize()
    n, nf = model.size, model.size // 2   # the busbar alone: [Y (nf), V (nf)]
    y = np.zeros(n)

    def jac(cj):
        d, i, p = model.jacobian(0.0, y, y, cj)
        return sps.csc_matrix((d, i, p), shape=(n, n))

    J0 = jac(0.0)
    w = 2 * np.pi * f_hz
    # window start: the load's x0 less window_lag_spans (6) spans = 440 m; 0.5 m elements
    x = 440.0 + 0.5 * np.arange(nf // 2)
    b = np.zeros(n, complex)
    b[nf + 2 * int(np.argmin(np.abs(x - 500.0)))] = 1.0
    Y = spsl.spsolve((J0 + 1j * w * (jac(1.0) - J0)).tocsc(), b)
    return x, Y[0:nf:2], w


@pytest.mark.independent
def test_absorbing_layers_reflect_little_against_the_infinite_beam():
    """Reflection from the window's layers, measured against the closed form of an infinite
    Euler-Bernoulli beam under a harmonic point force F e^{i w t},
    w(x) = -F / (4 EI k^3) (e^{-k|x|} + i e^{-ik|x|}), k = (w^2 m / EI)^(1/4): any wave the
    layers reflect adds to it in the interior (470..550 m, between the layers). Measured, as
    max |w_pcsim - w| / (F / 4 EI k^3), i.e. the reflected amplitude: 6.9e-3 at 5 Hz, 2.7e-3 at
    10 Hz, 4.3e-3 at 20 Hz (wavelengths 13.7 m to 6.8 m against the 30 m layers; the FE mesh's
    dispersion is part of it); tolerance 1.5e-2. Without layers the window's free ends reflect
    everything (measured 1.1 to 8.5). Below the layers' reach: 15 % at 2 Hz and 57 % at 1 Hz on
    this free beam (wavelengths 22 and 31 m); on the supported busbar no bending wave propagates
    below the first pass band, which starts at the simply supported span's frequency (2.35 Hz
    for the default 10 m spans)."""
    EI, m = 1.61e5, 7.2
    for f_hz in (5.0, 10.0, 20.0):
        errs = []
        for sponge in (200.0, 0.0):
            x, Y, w = _harmonic_window_response(f_hz, sponge)
            k = (w * w * m / EI) ** 0.25
            A = -1.0 / (4 * EI * k**3)
            ref = A * (np.exp(-k * np.abs(x - 500.0)) + 1j * np.exp(-1j * k * np.abs(x - 500.0)))
            inner = (x >= 470.0) & (x <= 550.0)
            errs.append(np.abs(Y - ref)[inner].max() / abs(A))
        print(f"{f_hz:g} Hz: reflected amplitude {errs[0]:.2e} with layers, {errs[1]:.2f} without")
        assert errs[0] < 1.5e-2
        assert errs[1] > 0.5


# --- the window on a rough bracket line: static ends and the entering busbar at rest ---

_SPAN, _ELEMENTS = 10.0, 10


def _rough_busbar(n_spans, window=None):
    """Busbar on 10 m spans (the default EI, mass and support stiffness) hung on a rough
    bracket line: a random walk sampled every 0.5 m, long and short waves, 3.6 mm at most."""
    rng = np.random.default_rng(11)
    lx = np.arange(-10.0, 510.0, 0.5)
    ly = np.cumsum(rng.normal(0.0, 2e-4, lx.size))
    line = _core.BracketLine()
    line.x0, line.dx, line.y = float(lx[0]), 0.5, list(ly - ly.mean())
    p = _core.BusbarParams()
    p.node_x = list(np.linspace(0.0, n_spans * _SPAN, n_spans * _ELEMENTS + 1))
    p.EI, p.mass_per_length, p.rayleigh_beta = 1.61e5, 7.2, 1e-4
    sups = []
    for i in range(n_spans + 1):
        s = _core.BusbarSupport()
        s.x, s.stiffness = i * _SPAN, 1e7
        sups.append(s)
    p.supports, p.brackets = sups, line
    if window is not None:
        p.window = window
    m = _core.Model()
    beam = m.add_busbar("busbar", p)
    m.finalize()
    return m, beam, np.abs(ly - ly.mean()).max()


def _window(start=0.0, static_end=60.0):
    """A 12-span window on a 400 m line following a load at 10 m/s, no absorbing layers."""
    w = _core.BusbarWindow()
    w.enabled, w.x0, w.speed = True, 0.0, 10.0
    w.start, w.shift_length, w.lag, w.max_shifts = start, _SPAN, 30.0, 100
    w.static_end_length, w.line_length = static_end, 400.0
    return w


def _rest(model):
    opts = _core.SolverOptions()
    opts.t_end = 1.0
    y, _ = _core.Integrator(model, opts).solve_static(model, 0.0, model.initial_guess())
    return np.asarray(y)


def _lateral(beam, y):
    return np.array([y[beam.y_index(2 * i)] for i in range(12 * _ELEMENTS + 1)])


@pytest.fixture(scope="module")
def whole_rest():
    """The whole 400 m busbar's static line on its brackets (no window)."""
    m, beam, amp = _rough_busbar(40)
    v = np.array([_rest(m)[beam.y_index(2 * i)] for i in range(40 * _ELEMENTS + 1)])
    return np.linspace(0.0, 400.0, v.size), v, amp


@pytest.mark.independent
@pytest.mark.parametrize("start", [0.0, 100.0])
def test_static_ends_make_the_window_rest_where_the_whole_line_rests(whole_rest, start):
    """The window's static line on rough brackets against the whole busbar's, node by node:
    with 6 spans condensed beyond each end it is the whole line's to 1e-4 of the brackets'
    amplitude (measured: 1.2e-5 at the line's start, 9e-6 mid-line); with bare ends its end
    spans bend as a free end does, off by 5-7 % (measured). A wrong sign or factor in the
    condensed stiffness or load, or a support left out of it, moves the ends."""
    x, v_whole, amp = whole_rest
    ref = np.interp(start + np.linspace(0.0, 120.0, 12 * _ELEMENTS + 1), x, v_whole)
    m, beam, _ = _rough_busbar(12, _window(start))
    err = np.abs(_lateral(beam, _rest(m)) - ref).max() / amp
    m0, beam0, _ = _rough_busbar(12, _window(start, static_end=0.0))
    err_bare = np.abs(_lateral(beam0, _rest(m0)) - ref).max() / amp
    assert err < 1e-4
    assert err_bare > 0.02


@pytest.mark.independent
def test_busbar_entering_at_a_shift_enters_at_rest(whole_rest):
    """Nine shifts of the window with nothing on the busbar: the busbar that enters is put at
    its rest given the node it joins, so the window stays at rest, on the whole line's static
    line. Measured: 2e-5 of the brackets' amplitude off it, rates 1e-8 m/s, 159 steps. With
    bare ends (the entering busbar pulls on the node it joins): 7.6e-2 off, 3e-3 m/s and
    13 600 steps; on the brackets' line node by node (before), the roughness itself bends."""
    x, v_whole, amp = whole_rest
    out = {}
    for static_end in (60.0, 0.0):
        m, beam, _ = _rough_busbar(12, _window(static_end=static_end))
        opts = _core.SolverOptions()
        opts.t_end, opts.output_interval, opts.store_states = 12.5, 0.5, True
        r = _core.Integrator(m, opts).run()
        assert r.status == "ok", r.message
        assert beam.shifts == 9 and beam.origin == 90.0
        y = np.asarray(r.states)[-1]
        ref = np.interp(beam.origin + np.linspace(0.0, 120.0, 12 * _ELEMENTS + 1), x, v_whole)
        out[static_end] = (np.abs(_lateral(beam, y) - ref).max() / amp,
                           np.abs(y[beam.n_free:]).max())
    assert out[60.0][0] < 1e-4 and out[60.0][1] < 1e-6
    assert out[0.0][0] > 0.02 and out[0.0][1] > 1e-4


def test_static_ends_jacobian_against_central_differences():
    """Both static ends in force (the window mid-line): the model's Jacobian, the condensed
    2 x 2 stiffness blocks included, against central differences of its residual."""
    m, beam, _ = _rough_busbar(12, _window(start=100.0))
    y = _rest(m) + 1e-4 * np.random.default_rng(3).normal(size=m.size)
    assert_jacobian_matches_central_differences(m, 0.0, y, np.zeros(m.size), 1e3)


@pytest.mark.self_check
def test_the_verified_car_window_matches_the_whole_line(request):
    """The car (rigid-flexible pantograph, busbar hung on the rough track beam, 80 km/h) in
    the middle of a 2 km line, 4 s: under the window with the verified settings (60 spans,
    24 behind the load, 10-span layers at 25 1/s; CAR_WINDOW) against the whole busbar, whose
    ends are 1 km away. Measured: mean, SD, max, min within 3.3e-5 over 4 s (2.3e-4 over
    8 s), and at most 0.006 N apart (0.10 N over 8 s). The oscillator's window settings (30 spans, lag 6, 3-span
    layers at 200 1/s) were 1.1 % off in SD and 1.5 % in min over 8 s, and 0.9 N apart in the
    second second (README, Performance)."""
    cfg = load_config(request.config.rootpath / "examples" / "oscillator_multispan.toml")
    cfg = cfg.with_overrides({"busbar.n_spans": 200, "busbar.probes": [], "load.x0": 1000.0,
                              "load.speed_kmh": 80.0, "simulation.t_end": 4.0,
                              "load.kind": "vehicle", "pantograph.model": "rigid-flexible",
                              "track.seed": 1})
    whole = pcsim.simulate(cfg)
    win = pcsim.simulate(cfg.with_overrides({"busbar.window_spans": 60,
                                             "busbar.window_lag_spans": 24,
                                             "busbar.window_sponge_spans": 10,
                                             "busbar.window_sponge_damping": 25.0}))
    assert whole.ok and win.ok, (whole.message, win.message)
    assert win.stats["scheduled_events"] >= 6
    assert win.stats["n_unknowns"] < 0.4 * whole.stats["n_unknowns"]
    a = whole.signals["contact_force"][whole.time >= 1.0]
    b = win.signals["contact_force"][win.time >= 1.0]
    for stat in (np.mean, np.std, np.max, np.min):
        assert abs(stat(b) / stat(a) - 1) < 2e-4, stat.__name__
    assert np.abs(b - a).max() < 0.05


@pytest.mark.independent
def test_a_failed_restart_after_a_shift_is_retried_from_the_shift(request):
    """On a fine mesh (0.125 m elements) the window's new back end starts each shift with an
    initial layer: the moment of the dropped element is gone and the end node's rotation
    settles in about 1e-7 s (stiffness-proportional damping), which no step near IDA's last
    one passes. Measured before the retry: the 1 km crossing failed at the shift at
    t = 12.58 s (3.13 s with bare ends), repeated error-test failures at the end node's theta.
    The retry restarts once from the shift's state with IDA's own first step. Checked
    against the same run with steps capped at 0.2 ms, which never needs a retry. The case's
    first restart fails with KLU on the whole first-order system; with the kinematic rows
    eliminated (the default) the round-off differs and this restart passes (the 1 km
    crossing on this mesh still takes 8 retries in 86 shifts, measured): the default run
    must agree too. The retried run keeps the rotations at atol in rad
    (busbar_rotation_tolerance = 'unit', the rule when this was measured): under the default
    'deflection' rule the end node's theta is held 54x looser on this mesh and the first
    restart passes as well (measured 2026-12-25), so the retry would go unexercised."""
    cfg = load_config(request.config.rootpath / "examples" / "oscillator_multispan.toml")
    cfg = cfg.with_overrides({"busbar.probes": [], "busbar.elements_per_span": 80,
                              "busbar.n_spans": 20, "busbar.window_spans": 8,
                              "busbar.window_lag_spans": 2, "busbar.window_sponge_spans": 2,
                              "busbar.window_static_end_spans": 0, "simulation.t_end": 2.2})
    default = pcsim.simulate(cfg)
    cfg = cfg.with_overrides({"solver.kinematic_elimination": "off",
                              "solver.busbar_rotation_tolerance": "unit"})
    r = pcsim.simulate(cfg)
    capped = pcsim.simulate(cfg.with_overrides({"solver.max_step": 2e-4}))
    assert r.ok and capped.ok, (r.message, capped.message)
    assert r.stats["scheduled_events"] == capped.stats["scheduled_events"] == 2
    assert r.stats["event_restart_retries"] == 1  # the first restart failed, its retry ran
    assert capped.stats["event_restart_retries"] == 0
    f, g = r.signals["contact_force"], capped.signals["contact_force"]
    assert np.abs(f - g).max() < 2e-3 * np.ptp(g)  # measured 0.038 N of 50 N peak to peak
    assert default.ok, default.message
    assert np.abs(default.signals["contact_force"] - g).max() < 2e-3 * np.ptp(g)
