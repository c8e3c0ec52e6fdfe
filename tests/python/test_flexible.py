"""Floating-frame flexible bodies (pcsim.flexible + the C++ multibody engine).

Independent references: Euler-Bernoulli cantilever frequencies (roots of cos cosh = -1) and
static tip deflection P L^3 / 3 E I; the full FE model of the same link (all its modes, exact
modal superposition) for a dynamic step response; conservation of energy and of angular
momentum of a free flexible body, the momentum reconstructed from the raw mass points (not
from the invariants the engine uses); the rigid body's mass matrix (m, m L^2 / 12) at q_f = 0.
"""

import numpy as np
import pytest
import scipy.linalg as sl

from pcsim import _core, flexible
from pcsim.analysis import linearized_modes

# A flat steel strip, much stiffer out of plane and in torsion than in plane, so that the
# lowest six modes of the cantilever contain its first four in-plane bending modes.
STRIP = flexible.BeamSection(E=210e9, G=81e9, rho=7850.0, A=2.5e-4, Iy=400 * 5.2e-10,
                             Iz=5.2e-10, J=1e-6)
L = 1.0


def clamped_link(link, tip_force=None):
    """The link's node 0 welded to the ground; optional constant tip force (world)."""
    model = _core.Model()
    mbs = model.add_multibody("mb")
    b = _core.BodyParams()
    b.name, b.flex, b.r0 = "link", link.flexible_data(), [L / 2, 0.0, 0.0]
    ib = mbs.add_body(b)
    j = _core.JointParams()
    j.name, j.type = "clamp", _core.JointType.fixed
    j.i, j.j = _core.Marker(ib, node=0), _core.Marker(_core.GROUND, [0.0, 0.0, 0.0])
    mbs.add_joint(j)
    if tip_force is not None:
        f = _core.ForceParams()
        f.name, f.point_force, f.i, f.force = "tip", True, _core.Marker(ib, node=link.n_nodes - 1), tip_force
        mbs.add_force(f)
    s = _core.SensorParams("tip", _core.Marker(ib, node=link.n_nodes - 1))
    mbs.add_sensor(s)
    model.finalize()
    return model, mbs, ib


@pytest.mark.independent
def test_cantilever_frequencies_against_euler_bernoulli():
    link = flexible.beam_link(L, STRIP, n_elements=20, n_modes=6, kind="craig-bampton",
                              boundary_nodes=(0,))
    model, _, _ = clamped_link(link)
    f = linearized_modes(model, model.initial_guess())["frequency"]
    inplane = flexible.cantilever_frequencies(L, STRIP, 4, plane="xy")
    outplane = flexible.cantilever_frequencies(L, STRIP, 1, plane="xz")
    expected = np.sort(np.concatenate([inplane, outplane]))
    assert len(f) == 6
    rel = np.abs(f[:5] - expected) / expected
    assert rel.max() < 5e-3, (f, expected)
    # the FFRF system reproduces the reduced FE model's own frequencies (nothing lost in the
    # invariants): the 20-element FE cantilever solved directly (its first six modes span the
    # CB basis here); the QZ eigensolver on the DAE pencil, whose eigenvalues span 1 to 1e12,
    # resolves the lowest one to about 1e-6
    w2 = sl.eigh(link.K[6:, 6:], link.M[6:, 6:], eigvals_only=True, subset_by_index=[0, 5])
    assert np.allclose(f, np.sqrt(w2) / (2 * np.pi), rtol=1e-5)


def test_free_modes_are_a_poor_cantilever_basis():
    """Free-free modes cannot represent the clamped root: the first frequency is far too high
    (why the pantograph links use Craig-Bampton modes with the joint nodes as boundary)."""
    link = flexible.beam_link(L, STRIP, n_elements=20, n_modes=6, kind="free")
    model, _, _ = clamped_link(link)
    f1 = linearized_modes(model, model.initial_guess())["frequency"][0]
    assert f1 > 1.1 * flexible.cantilever_frequencies(L, STRIP, 1)[0]


@pytest.mark.independent
def test_static_tip_deflection():
    """CB with both end nodes as boundary and no fixed-interface modes: the six flexible
    modes span the static responses to any end load, so the tip deflection is the beam
    theory value (Hermite elements are nodally exact). The load is small (deflection 1e-4 L):
    the frame's rotation is exact (nonlinear) while the deformation is linear, so a large load
    differs from linear beam theory at second order in the slope."""
    P = 0.03
    link = flexible.beam_link(L, STRIP, n_elements=10, n_modes=6, kind="craig-bampton",
                              boundary_nodes=(0, -1), n_fixed_interface=0)
    model, _, _ = clamped_link(link, tip_force=[0.0, P, 0.0])
    o = _core.SolverOptions()
    integ = _core.Integrator(model, o)
    y, _ = integ.solve_static(model, 0.0, model.initial_guess())
    r = _core.Integrator(model, _opts(t_end=1e-6)).run()
    out = dict(zip(r.output_names, r.outputs.T))
    exact = P * L**3 / (3 * STRIP.E * STRIP.Iz)
    assert abs(out["mb_tip_y"][0] - exact) < 1e-6 * exact
    assert abs(y[0] - r.y0[0]) < 1e-12  # the run starts from the same static solution


def _opts(t_end, rtol=1e-8, atol=1e-10, dt=1e-3, static=True, store=False):
    o = _core.SolverOptions()
    o.rtol, o.atol, o.t_end, o.output_interval = rtol, atol, t_end, dt
    o.static_equilibrium, o.store_states = static, store
    return o


@pytest.mark.independent
def test_reduced_model_against_full_fe_step_response():
    """Step tip force on the clamped strip from rest: 6-mode FFRF model against the exact
    undamped response of the full 20-element FE model (all 120 modes). CB basis with the
    root as boundary and six fixed-interface modes; the truncated modes' static share of the
    tip response is ~(beta_1 / beta_6)^4 = 2e-4 (small load: linear regime, see above). A
    basis of constraint modes only (both ends as boundary, no fixed-interface modes) is
    statically exact but dynamically 4.5 % off here: asserted too, as the reason for the
    default."""
    P = 0.05
    T1 = 1 / flexible.cantilever_frequencies(L, STRIP, 1)[0]

    def error(link):
        model, _, _ = clamped_link(link, tip_force=[0.0, P, 0.0])
        r = _core.Integrator(model, _opts(t_end=2 * T1, dt=T1 / 200, static=False, rtol=1e-9,
                                          atol=1e-12)).run()
        assert r.status == "ok", r.message
        tip = dict(zip(r.output_names, r.outputs.T))["mb_tip_y"]
        K, M = link.K[6:, 6:], link.M[6:, 6:]
        w2, V = sl.eigh(K, M)
        F = np.zeros(K.shape[0])
        dof = 6 * (link.n_nodes - 2) + 1  # tip node's v (node 0's dofs removed)
        F[dof] = P
        ref = (V[dof, :] * (V.T @ F / w2)) @ (1 - np.cos(np.outer(np.sqrt(w2), r.t)))
        return np.abs(tip - ref).max() / np.abs(ref).max()

    cb = flexible.beam_link(L, STRIP, n_elements=20, n_modes=6, kind="craig-bampton",
                            boundary_nodes=(0,))
    assert error(cb) < 1e-3
    static_only = flexible.beam_link(L, STRIP, n_elements=20, n_modes=6, kind="craig-bampton",
                                     boundary_nodes=(0, -1), n_fixed_interface=0)
    assert error(static_only) > 1e-2


def _free_strip(n_modes=4):
    link = flexible.beam_link(L, STRIP, n_elements=12, n_modes=n_modes, kind="free")
    model = _core.Model()
    mbs = model.add_multibody("mb")
    b = _core.BodyParams()
    b.name, b.flex = "strip", link.flexible_data()
    b.flex.u0 = [0.3, 0.0, 0.2, 0.0][:n_modes]
    b.w0 = [0.5, 0.2, 3.0]
    b.v0 = [0.1, -0.2, 0.05]
    ib = mbs.add_body(b)
    model.finalize()
    return link, model, mbs, ib


def _conservation_errors(rtol):
    link, model, mbs, ib = _free_strip()
    r = _core.Integrator(model, _opts(t_end=1.0, rtol=rtol, atol=rtol * 1e-2, dt=0.01,
                                      static=False, store=True)).run()
    assert r.status == "ok", r.message
    nf = link.modes.shape[1]
    q0, u0 = mbs.q_index(ib), mbs.u_index(ib)
    Kf = np.diag((2 * np.pi * link.frequencies) ** 2)
    Phi_p = np.einsum("pik,kj->pij", link.point_N, link.modes)
    Psi_n = link.modes.reshape(link.n_nodes, 6, nf)[:, 3:6, :]
    energies, momenta, linear, strain = [], [], [], []
    for y in r.states:
        q, u = y[q0:q0 + 7 + nf], y[u0:u0 + 6 + nf]
        qf, uf = q[7:], u[6:]
        strain.append(0.5 * qf @ Kf @ qf)
        energies.append(mbs.kinetic_energy(y) + strain[-1])
        e0, e1, e2, e3 = q[3:7]
        A = np.array([[e0**2 + e1**2 - e2**2 - e3**2, 2 * (e1 * e2 - e0 * e3), 2 * (e1 * e3 + e0 * e2)],
                      [2 * (e1 * e2 + e0 * e3), e0**2 - e1**2 + e2**2 - e3**2, 2 * (e2 * e3 - e0 * e1)],
                      [2 * (e1 * e3 - e0 * e2), 2 * (e2 * e3 + e0 * e1), e0**2 - e1**2 - e2**2 + e3**2]])
        w = u[3:6]
        s = link.point_x + Phi_p @ qf
        rk = q[:3] + s @ A.T
        vk = u[:3] + (np.cross(w, s) + Phi_p @ uf) @ A.T
        H = (link.point_mass[:, None] * np.cross(rk, vk)).sum(axis=0)
        Om = w + Psi_n @ uf  # section angular velocities (body frame)
        H += A @ np.einsum("nij,nj->i", link.node_inertia, Om)
        momenta.append(H)
        linear.append((link.point_mass[:, None] * vk).sum(axis=0))
    energies, momenta, linear = map(np.array, (energies, momenta, linear))
    E0, H0, p0 = energies[0], momenta[0], linear[0]
    return (max(strain) / E0, np.abs(energies - E0).max() / E0,
            np.abs(momenta - H0).max() / np.linalg.norm(H0),
            np.abs(linear - p0).max() / np.linalg.norm(p0))


@pytest.mark.independent
def test_free_flexible_body_conserves_energy_and_angular_momentum():
    """A spinning free strip with elastic vibration (no gravity): energy, angular and linear
    momentum, the latter two reconstructed from the raw mass points and nodal rotary
    inertias, are constant up to the integration error, which falls with the tolerance
    (a formulation error would not). BDF damps the energy slightly (2e-7 at rtol 1e-11);
    momentum, a linear invariant, is kept to round-off level (3e-11)."""
    coarse = _conservation_errors(1e-9)
    fine = _conservation_errors(1e-11)
    assert fine[0] > 1e-3  # elastic energy is exchanged with the rigid motion
    assert fine[1] < 5e-7 and fine[1] < coarse[1] / 10, (coarse, fine)  # energy
    assert fine[2] < 1e-9 and coarse[2] < 1e-8, (coarse, fine)  # angular momentum
    assert fine[3] < 1e-9 and coarse[3] < 1e-9


@pytest.mark.independent
def test_mass_matrix_at_zero_deformation_is_the_rigid_body_one():
    link, model, mbs, ib = _free_strip()
    y = model.initial_guess()
    y[mbs.q_index(ib) + 7: mbs.q_index(ib) + 11] = 0.0
    M = mbs.mass_matrix(ib, y)
    m = STRIP.rho * STRIP.A * L
    rigid = np.diag([m, m, m, STRIP.rho * (STRIP.Iy + STRIP.Iz) * L, m * L**2 / 12, m * L**2 / 12])
    assert np.allclose(M[:6, :6], rigid, rtol=1e-12, atol=1e-15 * m)
    # free modes are mass-orthogonal to the rigid-body modes (mean-axis conditions) and
    # mass-normalised: the coupling blocks vanish and the modal mass is the identity
    assert np.abs(M[:6, 6:]).max() < 1e-8 * m
    assert np.allclose(M[6:, 6:], np.eye(4), atol=1e-10)


def test_mode_table_and_bad_input():
    link = flexible.beam_link(L, STRIP, n_elements=6, n_modes=3)
    table = link.mode_table()
    assert "craig-bampton" in table and len(table.splitlines()) == 4
    with pytest.raises(ValueError, match="n_modes"):
        flexible.beam_link(L, STRIP, n_modes=13)  # beyond the engine limit (MAX_MODES = 12; was 6)
    with pytest.raises(ValueError, match="length"):
        flexible.beam_link(-1.0, STRIP)
    with pytest.raises(ValueError, match="BeamSection.E"):
        flexible.BeamSection(E=-1, G=1, rho=1, A=1, Iy=1, Iz=1, J=1)
    model = _core.Model()
    mbs = model.add_multibody("mb")
    b = _core.BodyParams()
    b.name, b.flex = "x", link.flexible_data()
    ib = mbs.add_body(b)
    j = _core.JointParams()
    j.name, j.i, j.j = "bad", _core.Marker(ib, node=99), _core.Marker(_core.GROUND)
    with pytest.raises(ValueError, match="node 99"):
        mbs.add_joint(j)


@pytest.mark.independent
def test_spinning_beam_centrifugal_stretch_against_code_aster_benchmark():
    """Published benchmark: a beam spinning about an axis through one end stretches under its
    centrifugal load; code_aster's validation manual V3.04.105 gives the reference solution
    with the elongation kept in the load, U_x(x) = sin(a x) / (a cos(a L)) - x,
    a = omega sqrt(rho / E) (its V3.04.104 neglects the elongation: U = rho w^2 (x L^2 -
    x^3 / 3) / 2E). Here a free beam of length 2 L' spins about its centre, which by symmetry
    is the benchmark's beam of length L' clamped on the axis; a soft material makes the
    elongation term visible (a L' = 0.27). The beam is stiff in bending and torsion (section
    values of a test), so its six lowest free modes are axial; modal damping lets the axial
    vibration die out; the spin slows as the beam stretches (angular momentum is conserved),
    so the final spin rate enters the reference."""
    E, rho, L, A = 1e7, 7850.0, 1.0, 1e-4
    sec = flexible.BeamSection(E=E, G=E / 2.6, rho=rho, A=A, Iy=2e-4, Iz=2e-4, J=4e-2)
    link = flexible.beam_link(L, sec, n_elements=40, n_modes=6, kind="free", damping_ratio=0.5)
    model = _core.Model()
    mbs = model.add_multibody("mb")
    b = _core.BodyParams()
    b.name, b.flex, b.w0 = "beam", link.flexible_data(), [0.0, 0.0, 20.0]
    ib = mbs.add_body(b)
    for n in (0, link.n_nodes - 1):
        mbs.add_sensor(_core.SensorParams(f"n{n}", _core.Marker(ib, node=n)))
    model.finalize()
    o = _opts(t_end=1.5, rtol=1e-8, atol=1e-10, dt=0.01, static=False, store=True)
    r = _core.Integrator(model, o).run()
    assert r.status == "ok", r.message
    out = dict(zip(r.output_names, r.outputs.T))
    ends = [np.array([out[f"mb_n{n}_{k}"][-1] for k in "xyz"]) for n in (0, link.n_nodes - 1)]
    stretch = np.linalg.norm(ends[1] - ends[0]) / 2 - L / 2
    w = r.states[-1][mbs.u_index(ib) + 5]
    assert 18.0 < w < 19.5  # slowed from 20 rad/s
    a, half = w * np.sqrt(rho / E), L / 2
    reference = np.sin(a * half) / (a * np.cos(a * half)) - half
    linear_load = rho * w**2 * half**3 / (3 * E)
    assert abs(stretch - reference) < 2e-3 * reference, (stretch, reference)
    assert abs(linear_load - reference) > 2e-2 * reference  # the benchmark discriminates


@pytest.mark.independent
def test_modal_damping_of_a_free_flexible_body():
    """The links' modal damping (pantograph.modal_damping) as the engine applies it: a free
    body in zero gravity with free-free modes (mass-orthogonal to its rigid motion, so the
    linearised system decouples) must have every elastic mode at exactly that damping ratio,
    -Re s / |s| = zeta (the definition), and at the free-free Euler-Bernoulli frequencies
    (beta L = 4.730, 7.853, 10.996, 14.137 in the strip's soft plane; 20 elements: measured
    within 2e-6 to 1.7e-4, tolerance 1e-3). Measured: zeta within 1e-9 (the QZ eigensolver). A modal damping
    coefficient of zeta w instead of 2 zeta w, or of the wrong sign, fails by 0.5 zeta."""
    zeta = 0.02
    link = flexible.beam_link(L, STRIP, n_elements=20, n_modes=4, kind="free",
                              damping_ratio=zeta)
    model = _core.Model()
    mbs = model.add_multibody("mb", [0.0, 0.0, 0.0])
    b = _core.BodyParams()
    b.name, b.flex, b.r0 = "link", link.flexible_data(), [0.0, 0.0, 0.0]
    mbs.add_body(b)
    model.finalize()
    m = linearized_modes(model, model.initial_guess())
    f, z = m["frequency"], m["damping_ratio"]
    EI, mu = STRIP.E * STRIP.Iz, STRIP.rho * STRIP.A
    beam = np.array([4.730040745, 7.853204624, 10.99560784, 14.13716549]) ** 2 / (2 * np.pi * L**2) * np.sqrt(EI / mu)
    print(f"free body: f = {f} Hz (beam theory, in plane: {beam}), zeta = {z}")
    assert len(f) == 4
    np.testing.assert_allclose(z, zeta, rtol=0, atol=1e-9)
    np.testing.assert_allclose(f, beam, rtol=1e-3)
    # and the pantograph's configuration reaches its links
    from pcsim.config import load_config_dict
    from pcsim.pantograph import add_pantograph
    p = load_config_dict({"load": {"kind": "pantograph", "speed": 10.0},
                          "pantograph": {"model": "rigid-flexible", "modal_damping": 0.035}}
                         ).to_dict()["pantograph"]
    pan = add_pantograph(_core, _core.Model().add_multibody("p"), p, origin=[0.0, 0.0, 0.0])
    assert {n: l.damping_ratio for n, l in pan.links.items()} == {n: 0.035 for n in pan.links}


def _eigh_rotating_pairs(angle):
    """scipy.linalg.eigh with the vectors of every pair of equal eigenvalues turned by `angle`
    within their eigenspace and every other vector's sign flipped: an equally valid answer,
    the kind another LAPACK build gives.
    A subset request computes two more values first, so a pair cut by the subset's end is
    turned before the cut, as a solver that ordered the pair otherwise would return it."""
    orig = sl.eigh

    def eigh(a, b=None, **kw):
        sub = kw.pop("subset_by_index", None)
        if sub is not None:
            kw["subset_by_index"] = [sub[0], min(sub[1] + 2, a.shape[0] - 1)]
        w, v = orig(a, b, **kw)
        v = v.copy()
        c, s = np.cos(angle), np.sin(angle)
        i = 0
        while i < len(w) - 1:
            if w[i] > 0 and abs(w[i + 1] - w[i]) <= 1e-10 * w[i]:
                v[:, i], v[:, i + 1] = c * v[:, i] + s * v[:, i + 1], -s * v[:, i] + c * v[:, i + 1]
                i += 2
            else:
                i += 1
        v[:, 1::2] *= -1
        if sub is not None:
            n = sub[1] - sub[0] + 1
            w, v = w[:n], v[:, :n]
        return w, v
    return eigh


def _projector(link):
    Phi = link.modes
    return Phi @ np.linalg.solve(Phi.T @ link.M @ Phi, Phi.T @ link.M)


@pytest.mark.parametrize("n_modes, stations", [(4, ()), (3, ()), (4, (0.15,)), (1, ())])
def test_a_tube_link_basis_does_not_depend_on_the_eigensolver_within_a_pair(monkeypatch, n_modes,
                                                                             stations):
    """A tube bends alike in both planes: each bending frequency is a pair, and within a pair
    the eigensolver's vectors are arbitrary, as is each vector's sign. The link's modal space
    (its mass-orthogonal projector) and its modes themselves (the modal coordinates a run
    writes) must be the same whichever vectors it returns, and its frequencies come in whole
    pairs, in-plane (body y) bending first. Keeping one vector of a cut pair gave a basis that bent in an arbitrary plane:
    the rigid-flexible car's converged contact-force SD differed by 0.18 % between two
    machines (the pantograph's lower and upper frames, fixed-interface modes 4 and 5)."""
    tube = flexible.BeamSection.tube(0.04, 0.003)
    make = lambda: flexible.beam_link(0.45, tube, n_elements=8, n_modes=n_modes,
                                      boundary_nodes=(0, -1), stations=stations)
    ref = make()
    f = ref.frequencies
    bending = [k for k in range(len(f)) if np.isclose(f, f[k], rtol=1e-8).sum() == 2]
    assert bending, "the case must contain bending pairs"
    assert all(np.isclose(f, f[k], rtol=1e-8).sum() % 2 == 0 for k in bending)
    assert len(f) >= n_modes
    for angle in (0.3, 1.1):
        monkeypatch.setattr(flexible.linalg, "eigh", _eigh_rotating_pairs(angle))
        other = make()
        monkeypatch.undo()
        np.testing.assert_allclose(other.frequencies, f, rtol=1e-10)
        np.testing.assert_allclose(_projector(other), _projector(ref), atol=1e-8)
        np.testing.assert_allclose(other.modes, ref.modes, atol=1e-8 * np.abs(ref.modes).max())
    k = bending[0]  # the first of the first pair bends in the body x-y plane
    y, z = np.abs(ref.modes[1::6, k]).max(), np.abs(ref.modes[2::6, k]).max()
    assert z < 1e-8 * y