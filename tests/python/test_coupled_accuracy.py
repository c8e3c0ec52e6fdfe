"""Integration accuracy of the coupled car + pantograph + busbar model at the automatic solver
settings (BDF order <= 2, atol 1e-9 for multibody models; see solver.max_order and
solver.atol in docs/config.md), against a tight reference (BDF order 5, rtol 1e-8,
atol 1e-10): the contact-force SD and history agree. (An assertion that atol 1e-8 must be
more than 2 % off was removed: it measured one realisation of the track, 3 % off with the RMS
norm and 1.4 % with the block norm before the calibration was placed on the run's own track,
and it fails whenever the model gets more accurate, issue 18.)"""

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
    # measured: 0.13 % and 0.077 N at the defaults (2026-12-24: orientations against the
    # quaternion norm, step hold; 0.10 % and 0.055 N with the earlier rules; 0.66 %, 0.117 N
    # with the RMS norm)
    assert abs(auto.std() / ref.std() - 1) < 1e-2, (auto.std(), ref.std())
    assert np.abs(auto - ref).max() < 0.2  # N, against an SD of about 2 N
