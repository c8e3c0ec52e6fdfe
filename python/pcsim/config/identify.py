"""The [identify] section of an identification file (``pcsim identify``), declared once.

An identification file is a TOML file with

* ``[identify]``: the keys below; ``identify.study`` names the study whose cases (base
  config, models, speeds) every evaluation runs;
* ``[identify.parameters."section.key"]``: one table per free parameter, with ``lower``,
  ``upper``, ``basis`` (why these bounds), optional ``scale`` ('linear' or 'log') and
  ``models`` (the models it applies to; default all);
* targets: ``[[identify.target]]`` tables (``model``, ``speed_kmh``, ``metric``,
  ``value``, ``sigma``, ``basis``), a CSV table of the same columns
  (``identify.targets_file``), and/or ``[[identify.measurement]]`` tables naming a measured
  signal file that the study's evaluation turns into targets.

The parameter and target tables are read by :mod:`pcsim.identify.spec`; this module
declares the scalar keys, validated like every other configuration section.
"""

from __future__ import annotations

from .schema import Param, Schema, Section
from .study import _TEXT

__all__ = ["IDENTIFY_SCHEMA"]

IDENTIFY = Section(
    "identify",
    "An identification (`pcsim identify IDENT --out DIR`): the free parameters "
    "(`[identify.parameters.\"section.key\"]`, each with bounds and their basis) are fitted "
    "so that the study's cases reproduce the targets (weighted residuals of seed-averaged "
    "statistics, the same seeds at every parameter set). A space-filling design of full "
    "runs, then rounds of a global optimizer (SciPy's differential evolution) on a radial "
    "basis surrogate of the runs, each round's optimum run in full; then finite-difference "
    "sensitivities at the best run, the parameters' uncertainty and identifiability, and a "
    "cross-validation over the speeds. Every run goes through the case engine of `pcsim "
    "study` into DIR/cases/ (local processes or Dask); the same command resumes.",
    (
        Param("description", str, "-", default="", pattern=_TEXT, pattern_text="be text",
              doc="What the identification is; written at the top of the report."),
        Param("discussion", str, "-", default="", pattern=_TEXT, pattern_text="be text", doc=(
            "What the identification shows and why, in words (written after a run, from its "
            "report); printed under 'Reason for the differences'. Not part of what makes two "
            "identifications the same. Default: empty.")),
        Param("study", str, "-", pattern=_TEXT, pattern_text="be a path", doc=(
            "The study file (relative to this file) whose base config, models and speeds "
            "the runs use. Required.")),
        Param("seeds", list, "-", default=[], item=int, ge=0, doc=(
            "Irregularity seeds every parameter set is run on (common random numbers: the "
            "same seeds everywhere, so differences between parameter sets carry no seed "
            "noise). Default: the study's seeds.")),
        Param("noise_seeds", list, "-", default=[], item=int, ge=0, doc=(
            "Extra seeds run once, at the centre of the box, to estimate the seed spread of "
            "every target's metric together with the fit seeds (the weights and the "
            "uncertainty rest on it; with common random numbers more parameter sets add no "
            "degrees of freedom, only more seeds do; the intervals use Student's t for "
            "them). Default: none (the fit seeds' spread at the centre).")),
        Param("targets_file", str, "-", default="", pattern=_TEXT, pattern_text="be a path",
              doc=("A CSV table of targets (columns model, speed_kmh, metric, value, sigma, "
                   "basis), relative to this file; added to the [[identify.target]] tables. "
                   "Default: none.")),
        Param("target_runs", int, "-", default=1, ge=0, doc=(
            "How many random realizations each target value is the mean of: 1 (default) "
            "for one measured or published run, whose own realization scatters with the "
            "seed spread; 0 for a target that is an expectation. The weight of a target "
            "is 1 / (sigma^2 + s^2 (1/n_seeds + 1/target_runs)), s the seed spread of its "
            "metric at the centre of the box (see noise_seeds).")),
        Param("initial_points", int, "-", default=0, ge=0, doc=(
            "Parameter sets of the initial space-filling design (Latin hypercube plus the "
            "centre of the box). Default 0: 4 x the number of parameters + 1.")),
        Param("iterations", int, "-", default=8, ge=0, doc=(
            "Surrogate rounds after the design: each fits the surrogate to every run so "
            "far, minimises it globally and runs its optimum. Default 8.")),
        Param("tolerance", float, "-", default=0.01, gt=0.0, doc=(
            "Stop the rounds early (after 3 at least) when the best run's objective has "
            "improved by less than this fraction over the last two rounds and the "
            "surrogate predicted the last run's objective within 10 % (or 1). Default 0.01.")),
        Param("fd_step", float, "-", default=0.05, gt=0.0, le=0.5, doc=(
            "Finite-difference step for the sensitivities, as a fraction of each "
            "parameter's bound interval (in its scale). Default 0.05: well above the "
            "solver's noise at rtol 1e-6, small against the curvature of the statistics.")),
        Param("cross_validate", bool, "-", default=True, doc=(
            "Leave one speed out in turn: fit on the other speeds' targets (on the "
            "surrogate), run the held-out speed at that fit and compare with its targets. "
            "Default true (needs targets at two speeds or more).")),
        Param("optimizer_seed", int, "-", default=1, ge=0, doc=(
            "Random seed of the design and of the optimizer, so that a repeated command "
            "proposes the same parameter sets and finds them done (resume).")),
        Param("workers", int, "-", default=2, ge=1, doc=(
            "Cases run at the same time on local processes. Default 2: the project's 2-core "
            "machines.")),
        Param("max_runs", int, "-", default=5000, ge=1, doc=(
            "Refuse an identification whose planned case count (parameter sets x cases "
            "each) exceeds this. Default 5000.")),
    ),
)

IDENTIFY_SCHEMA = Schema((IDENTIFY,))
