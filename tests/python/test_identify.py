"""Identification (``pcsim identify``): the search against responses whose parameters are
known (twin experiments), the identifiability flags, and named errors for bad input.

The analytic twins replace pcsim's runs by closed-form responses with common-random-number
seed noise, so the recovery is checked against the true parameters exactly; the pcsim twin
(test_identify_twin.py) runs the whole chain on real cases."""

from __future__ import annotations

import os
import textwrap

import numpy as np
import pytest

from pcsim.config import ConfigError
from pcsim.identify import Box, Search, identifiability, load_identification

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TINY = os.path.join(REPO, "tests", "python", "data", "identify", "tiny_study.toml")
SPEEDS = np.array([1.0, 2.0, 3.0])


def _noise(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, 1.0, n)


def _response(x, seed):
    """Two 'metrics' at three 'speeds': a * v + sqrt(b) and b / (1 + 0.1 v), plus seed noise
    (sd 0.05 and 0.1); the third parameter has no effect."""
    a, b, _ = x
    r = _noise(seed, 6)
    return np.concatenate([a * SPEEDS + np.sqrt(b) + 0.05 * r[:3],
                           b / (1 + 0.1 * SPEEDS) + 0.1 * r[3:]])


def _search(response, truth, box, fit_seeds=(1, 2, 3), target_seeds=(90,), **kw):
    values = np.mean([response(truth, s) for s in target_seeds], axis=0)

    def evaluate(xs, mask):
        out = []
        for x in xs:
            ys = np.array([response(x, s) for s in fit_seeds])
            out.append((np.where(mask, ys.mean(0), np.nan),
                        np.where(mask, ys.var(0, ddof=1), np.nan)))
        return out

    n = len(values)
    return Search(box, values, np.full(n, 1e-3), evaluate, n_seeds=len(fit_seeds),
                  target_runs=len(target_seeds), groups=[str(v) for v in SPEEDS] * (n // 3),
                  **kw)


def test_box_maps_both_scales_and_back():
    box = Box(np.array([0.5, 1.0, 0.0]), np.array([2.0, 4.0, 1.0]), np.array([False, True, False]))
    u = np.array([0.25, 0.5, 1.0])
    x = box.to_phys(u)
    assert x == pytest.approx([0.875, 2.0, 1.0], rel=1e-14)   # log: the geometric middle
    assert box.to_unit(x) == pytest.approx(u, rel=1e-14)
    h = 1e-7
    num = (box.to_phys(u + h) - box.to_phys(u - h)) / (2 * h)
    assert box.dphys_du(u) == pytest.approx(num, rel=1e-7)


TRUTH = np.array([1.3, 2.2, 0.4])


def _fitted():
    box = Box(np.array([0.5, 1.0, 0.0]), np.array([2.0, 4.0, 1.0]), np.array([False, True, False]))
    s = _search(_response, TRUTH, box)
    s.design()
    return s, box, s.search()


@pytest.mark.independent
def test_analytic_twin_recovers_the_parameters_and_flags_the_idle_one():
    truth = TRUTH
    s, box, best = _fitted()
    J, _ = s.sensitivities(best)
    ida = identifiability(J / s.scale[:, None], box, best.u, ["a", "b", "c"])
    # the two active parameters: within 2.5 standard errors of the truth, and fixed
    for j in (0, 1):
        assert abs(best.x[j] - truth[j]) <= 2.5 * ida["se"][j], (j, best.x, ida["se"])
        assert ida["fixed"][j]
    assert ida["se"][0] < 0.05 * truth[0]
    # the idle one: no sensitivity at all, an infinite standard error, not fixed
    assert not ida["fixed"][2] and np.isinf(ida["se"][2])
    assert any(set(u["direction"]) == {"c"} for u in ida["unresolved"])
    # the chi-square of the fit is of the order of its degrees of freedom, not far above
    assert best.objective < 4 * (len(s.values) - 2)


@pytest.mark.independent
def test_a_trade_off_is_flagged_as_a_correlated_pair():
    """Only the product a * b reaches the targets: the search fits the product, and the two
    come out as one unresolved combination with correlation near -1 (log scales)."""
    def response(x, seed):
        a, b = x
        r = _noise(seed, 3)
        return a * b * SPEEDS + 0.05 * r

    box = Box(np.array([0.5, 0.5]), np.array([2.0, 2.0]), np.array([True, True]))
    s = _search(response, np.array([1.2, 1.5]), box, iterations=4)
    s.design()
    best = s.search()
    assert best.x[0] * best.x[1] == pytest.approx(1.8, rel=0.03)
    J, _ = s.sensitivities(best)
    ida = identifiability(J / s.scale[:, None], box, best.u, ["a", "b"])
    assert ida["pairs"] and ida["pairs"][0][2] < -0.9
    assert len(ida["unresolved"]) == 1 and not any(ida["fixed"])


@pytest.mark.independent
def test_cross_validation_predicts_the_held_out_speed():
    s, _, _ = _fitted()
    folds = s.cross_validate()
    assert [f["group"] for f in folds] == ["1.0", "2.0", "3.0"]
    for f in folds:   # a held-out speed is predicted within its combined uncertainty
        z = s.z(f["run"].mean)[f["mask"]]
        assert np.all(np.abs(z) < 3), (f["group"], z)
        assert abs(f["x"][0] - TRUTH[0]) < 0.1


# -- bad input: named errors before anything runs ----------------------------------------

def _write(tmp_path, body: str) -> str:
    path = tmp_path / "ident.toml"
    path.write_text(textwrap.dedent(f"""\
        [identify]
        study = "{TINY}"
        """) + textwrap.dedent(body))
    return str(path)


_PARAM = """
[identify.parameters."pantograph.head_mass"]
lower = 1.0
upper = 6.0
basis = "assumed"
"""
_TARGET = """
[[identify.target]]
model = "rigid"
speed_kmh = 80.0
metric = "std"
value = 1.0
sigma = 0.1
"""


@pytest.mark.parametrize("body, key, words", [
    (_PARAM + _TARGET.replace('"std"', '"sd"'), "identify.target[0].metric",
     "not a metric the evaluation produces"),
    (_PARAM.replace("1.0", "-1.0") + _TARGET,
     'identify.parameters.pantograph.head_mass.lower', "outside the parameter's validity"),
    (_TARGET, "identify.parameters", "empty"),
    (_PARAM.replace("head_mass", "head_weight") + _TARGET,
     "identify.parameters.pantograph.head_weight", "unknown key"),
    (_PARAM + _TARGET.replace("80.0", "70.0"), "identify.target[0].speed_kmh",
     "not in study.speeds_kmh"),
    (_PARAM.replace("6.0", "0.5") + _TARGET, "identify.parameters.pantograph.head_mass",
     "must be below upper"),
    (_PARAM.replace('basis = "assumed"', 'basis = ""') + _TARGET,
     "identify.parameters.pantograph.head_mass.basis", "required"),
    (_PARAM + _TARGET.replace("sigma = 0.1", "sigma = 0.0"), "identify.target[0].sigma", "> 0"),
    (_PARAM + _TARGET.replace('"rigid"', '"flexible"'), "identify.target[0].model",
     "not in study.models"),
    (_PARAM + _TARGET + _TARGET, "identify.target", "given twice"),
    (_PARAM, "identify.target", "no targets"),
    (_PARAM.replace("head_mass", "n_modes") + _TARGET, "identify.parameters.pantograph.n_modes",
     "only real-valued"),
    (_PARAM.replace("head_mass", "model") + _TARGET, "identify.parameters.pantograph.model",
     "only real-valued"),
    ("iteration = 3\n" + _PARAM + _TARGET, "identify.iteration", "unknown"),
    ("noise_seeds = [1]\n" + _PARAM + _TARGET, "identify.noise_seeds", "not fit seeds"),
    ("max_runs = 10\n" + _PARAM + _TARGET, "identify.max_runs", "plans about"),
])
def test_bad_identification_files_are_refused_naming_the_key(tmp_path, body, key, words):
    with pytest.raises(ConfigError) as err:
        load_identification(_write(tmp_path, body))
    hits = [(k, r) for k, r in err.value.errors if k == key]
    assert hits and any(words in r for _, r in hits), err.value.errors


def test_a_parameter_a_model_sets_is_refused(tmp_path):
    body = _PARAM.replace("head_mass", "model") + _TARGET
    with pytest.raises(ConfigError):
        load_identification(_write(tmp_path, body))
    with pytest.raises(ConfigError) as err:   # the speed is the study's
        load_identification(_write(tmp_path, _PARAM.replace("pantograph.head_mass",
                                                            "load.speed_kmh") + _TARGET))
    assert any("set per case by the study" in r for _, r in err.value.errors)


def test_cli_refuses_a_bad_file_before_running(tmp_path, capsys):
    from pcsim.cli import main

    path = _write(tmp_path, _TARGET)
    assert main(["identify", path, "--out", str(tmp_path / "out")]) == 2
    assert "identify.parameters" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_measured_signal_file_becomes_targets_through_the_same_evaluation(tmp_path):
    """[[identify.measurement]]: a line-test CSV (t, contact force, head acceleration) is
    evaluated by the study's own [evaluation] (section by position, 20 Hz low-pass), so its
    SD is the one `pcsim run` would report for the same signal."""
    from pcsim.metrics.evaluation import evaluate_run
    from pcsim.study import load_study

    t = np.arange(0.0, 1.4, 1e-3)
    force = 58.7 + 3.0 * np.sin(2 * np.pi * 2.2 * t) + 0.5 * np.sin(2 * np.pi * 9.2 * t)
    acc = np.sin(2 * np.pi * 9.2 * t)
    path = tmp_path / "line_test_80.csv"
    np.savetxt(path, np.column_stack([t, force, acc]), delimiter=",",
               header="t [s],contact_force [N],car_head_ay [m/s^2]", comments="")
    body = _PARAM + textwrap.dedent(f"""
        [[identify.measurement]]
        file = "{path.name}"
        model = "rigid"
        speed_kmh = 80.0
        metrics = ["std", "mid_peak_hz"]
        sigma = [0.05, 0.1]
        """)
    ident = load_identification(_write(tmp_path, body))
    case = next(c for c in load_study(TINY).cases if c.speed_kmh == 80.0)
    want = evaluate_run(t, {"contact_force": force, "car_head_ay": acc}, case.config)
    got = {tg.metric: tg.value for tg in ident.targets}
    assert got["std"] == pytest.approx(want["std"], rel=1e-12)
    assert got["mid_peak_hz"] == pytest.approx(9.2, abs=0.05)
    with pytest.raises(ConfigError) as err:   # a file that is not there: named, not a crash
        load_identification(_write(tmp_path, body.replace(path.name, "missing.csv")))
    assert err.value.errors[0][0] == "identify.measurement[0].file"
