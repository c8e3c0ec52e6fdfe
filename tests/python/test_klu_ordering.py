"""KLU's fill-reducing ordering (solver.klu_ordering): 'auto' factors the run's first iteration
matrix with AMD and with COLAMD and keeps the sparser factors. Checked here: 'auto' keeps the
one with fewer L + U nonzeros (the car: COLAMD; the banded busbar and oscillator: AMD, with
the numbers of AMD bit for bit), every ordering gives the same contact force to within the
solver's tolerance (an ordering only changes the round-off of each linear solve), and a bad
value names the key."""

import os

import numpy as np
import pytest

from pcsim.config import ConfigError, load_config, load_config_dict
from pcsim.model import simulate

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

CAR = {"load": {"kind": "vehicle", "speed_kmh": 80, "x0": 5.0}, "busbar": {"n_spans": 4},
       "simulation": {"t_end": 0.6}, "pantograph": {"model": "rigid-flexible"}}
OSCILLATOR = load_config(os.path.join(ROOT, "examples", "oscillator_multispan.toml")).to_dict()
OSCILLATOR["busbar"].update(n_spans=4, probes=[15.0])
OSCILLATOR["simulation"]["t_end"] = 0.5


def _run(base, ordering, **solver):
    d = {k: dict(v) for k, v in base.items()}
    d["solver"] = {**d.get("solver", {}), "klu_ordering": ordering, **solver}
    r = simulate(load_config_dict(d))
    assert r.ok, r.message
    return r


@pytest.mark.parametrize("base, chosen", [(CAR, "colamd"), (OSCILLATOR, "amd")],
                         ids=["car", "oscillator"])
def test_auto_keeps_the_sparser_factors_and_the_result(base, chosen):
    runs = {o: _run(base, o) for o in ("auto", "amd", "colamd")}
    nnz = {o: r.stats["lu_nnz"] for o, r in runs.items()}
    assert runs["amd"].stats["klu_ordering"] == "amd"
    assert runs["colamd"].stats["klu_ordering"] == "colamd"
    assert runs["auto"].stats["klu_ordering"] == chosen
    assert nnz["auto"] == min(nnz["amd"], nnz["colamd"]) == nnz[chosen]
    assert runs["auto"].stats["klu_symbolic"] == 1  # one analysis for the run
    # the same run as with the chosen ordering alone, bit for bit
    for k in runs["auto"].signals:
        assert np.array_equal(runs["auto"].signals[k], runs[chosen].signals[k]), k
    # another ordering: other round-off, the same force to within the tolerances
    f = {o: r.signals["contact_force"] for o, r in runs.items()}
    scale = np.abs(f["amd"]).max()
    assert np.abs(f["colamd"] - f["amd"]).max() < 1e-3 * scale
    if base is CAR:
        # KLU on the whole first-order system: measured 26 057 against 30 619 (1 221
        # unknowns), 19 763 against 24 603 on this 40 m car; with the kinematic rows
        # eliminated AMD's factors are 22 480 and COLAMD's of the whole system still the
        # sparsest, which the run then keeps (solver.kinematic_elimination = 'auto')
        whole = {o: _run(base, o, kinematic_elimination="off").stats["lu_nnz"]
                 for o in ("amd", "colamd")}
        assert whole["colamd"] < 0.9 * whole["amd"]
        assert nnz["auto"] <= min(whole.values())


def test_bad_ordering_names_the_key():
    d = {k: dict(v) for k, v in OSCILLATOR.items()}
    d["solver"] = {**d["solver"], "klu_ordering": "metis"}
    with pytest.raises(ConfigError, match="solver.klu_ordering"):
        load_config_dict(d)
    d["solver"] = {**d["solver"], "klu_ordering": "auto", "kinematic_elimination": "maybe"}
    with pytest.raises(ConfigError, match="solver.kinematic_elimination"):
        load_config_dict(d)
