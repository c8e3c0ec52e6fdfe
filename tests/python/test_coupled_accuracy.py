"""Integration accuracy of the coupled car + pantograph + busbar model at the automatic solver
settings (BDF order <= 2, atol 1e-9 for multibody models; see solver.max_order and
solver.atol in docs/config.md), against a tight reference (BDF order 5, rtol 1e-8,
atol 1e-10): the contact-force SD and history agree; and atol 1e-8 with BDF2 is measurably
off (the reason the automatic atol is tighter for these models)."""

import numpy as np

from pcsim import simulate

CASE = {"load": {"kind": "vehicle", "speed_kmh": 40, "x0": 5.0}, "busbar": {"n_spans": 4},
        "simulation": {"t_end": 2.5}, "pantograph": {"model": "rigid"}}


def run(solver):
    r = simulate({**CASE, "solver": solver})
    assert r.ok, r.message
    keep = r.time > 0.5
    return r.signals["contact_force"][keep]


def test_automatic_settings_against_a_tight_reference():
    ref = run({"max_order": 5, "rtol": 1e-8, "atol": 1e-10})
    auto = run({})
    # measured: 0.32 % and 0.056 N with the default block norm (0.66 %, 0.117 N with 'rms')
    assert abs(auto.std() / ref.std() - 1) < 1e-2, (auto.std(), ref.std())
    assert np.abs(auto - ref).max() < 0.2  # N, against an SD of about 2 N
    loose = run({"atol": 1e-8, "error_norm": "rms"})
    assert abs(loose.std() / ref.std() - 1) > 2e-2  # 3 % measured: why it is 1e-9
    # with the block norm (issue 14) 1e-8 is closer, 1.4 % measured, but still outside the 1 %
    # that the automatic settings meet
    loose = run({"atol": 1e-8})
    assert abs(loose.std() / ref.std() - 1) > 1e-2
