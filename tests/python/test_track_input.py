"""Track irregularity crossing into the C++ core: the multibody tire element reads a sampled
profile with the same C1 cubic Hermite interpolation (np.gradient slopes) as the Python
reference pcsim.irregularity.SampledProfile.evaluate, checked through the tire's deflection
output at arbitrary positions between samples."""

import numpy as np

from pcsim import _core, irregularity as irr, tire


def _wheel_over(profile, x, z_centre=0.45):
    model = _core.Model()
    mbs = model.add_multibody("m")
    b = _core.BodyParams()
    b.name, b.mass, b.r0 = "wheel", 10.0, [x, 0.0, z_centre]
    ib = mbs.add_body(b)
    t = _core.TireParams()
    t.name, t.wheel, t.law = "t", _core.Marker(ib, [0.0, 0.0, 0.0]), _core.ua_tire_params(tire.params("running"))
    t.profile = mbs.add_profile(profile.x0, profile.dx, np.asarray(profile.values))
    mbs.add_tire(t)
    model.finalize()
    y = model.initial_guess()
    out = dict(zip(model.output_names, model.evaluate_outputs(0.0, y, np.zeros(model.size))))
    return out["m_t_delta"]


def test_core_interpolates_profiles_like_the_python_reference():
    spec = irr.table2_spectrum("running", alpha_unit="cm2")
    prof = irr.generate_ifft(spec, length=60.0, dx=0.05, n_min=0.05, n_max=4.0, seed=3)
    r = tire.params("running")["radius"]
    rng = np.random.default_rng(0)
    xs = prof.x0 + rng.uniform(1.0, 50.0, 25)
    for x in xs:
        delta = _wheel_over(prof, x)
        # flat tangent-plane geometry of the tire: delta = (r cos(gamma) - d), d the distance
        # from the centre to the tangent plane h(x) + h'(x)(s - x): d = (z - h) / sqrt(1 + h'^2)
        h, dh = float(prof.evaluate(x)), float(prof.evaluate(x, derivative=1))
        expected = r - (0.45 - h) / np.sqrt(1 + dh * dh)
        assert abs(delta - expected) < 1e-12, (x, delta, expected)
