"""The two multibody models of pcsim run (the rigid-flexible pantograph on a fixed busbar, the
car with the pantograph on the track beam) in short runs, for the regression test of the
public multibody API (test_multibody_api.py). Its answer files were first written by this
module at pcsim 975e923, before the pantograph and the car were rebuilt on pcsim.multibody
(the rebuilt models reproduced them to 7e-15 N); re-written when the links' modal bases were
made to end on whole clusters of equal frequencies, in a canonical order and sign
(pcsim.flexible: the earlier bases cut a bending pair and kept an eigensolver-dependent
vector of it)."""

import numpy as np

from pcsim import model as M
from pcsim.config import load_config_dict

CASES = {
    "pantograph": {"load": {"kind": "pantograph", "speed_kmh": 40.0, "x0": 5.0},
                   "busbar": {"n_spans": 2, "elements_per_span": 10},
                   "simulation": {"t_end": 0.2},
                   "pantograph": {"model": "rigid-flexible"}},
    "vehicle": {"load": {"kind": "vehicle", "speed_kmh": 40, "x0": 5.0},
                "busbar": {"n_spans": 3, "elements_per_span": 10},
                "simulation": {"t_end": 0.2},
                "track": {"spectrum": "none"},
                "pantograph": {"model": "rigid-flexible"}},
}
SIGNALS = {"pantograph": ["contact_force", "panto_head_y", "panto_lower_frame_q1"],
           "vehicle": ["contact_force", "car_head_y", "car_car_body_z", "car_lower_frame_q1"]}


def run(case):
    cfg = load_config_dict(CASES[case])
    o = M.solver_options(cfg)
    o.jacobian_reuse_steps = 0  # a fresh Jacobian at every setup, as in the file's run
    # and the error test, step control and Newton tolerance of the file's run (before
    # solver.rotation_tolerance, solver.step_hold, atol_multiplier 1e-3 and
    # solver.busbar_rotation_tolerance): the files check the models, not the solver's settings
    o.atol_rotation, o.step_hold_min, o.atol_multiplier = 0.0, 1.0, 1e-4
    o.lever_tolerances = False
    r = M.simulate(cfg, options=o)
    assert r.ok, r.message
    return r.time, np.column_stack([r.signals[s] for s in SIGNALS[case]])


if __name__ == "__main__":
    import os

    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
    for case in CASES:
        t, y = run(case)
        np.savetxt(os.path.join(here, f"regression_multibody_{case}.csv"), np.column_stack([t, y]),
                   delimiter=",", fmt="%.15e",
                   header=f"pcsim.flexible with whole clusters of modes; case {case!r} of "
                          f"multibody_regression_cases.py; columns: time_s, " + ", ".join(SIGNALS[case]))
        print(case, len(t))
