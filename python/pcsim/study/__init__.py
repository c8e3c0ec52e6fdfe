"""Parameter studies: many cases of one base configuration, evaluated together.

``pcsim study CONFIG --out DIR`` (or :func:`run_study`) expands a study file
(:mod:`pcsim.config.study`) into cases (speed x model x seed), runs them in
parallel processes, each into ``DIR/cases/<id>/`` in the format of ``pcsim run``,
then evaluates every case found in ``DIR`` as ``pcsim run`` does (its config's
``[evaluation]``: the busbar section by position, the field's indices) and writes

* ``DIR/summary.csv``: one row per (speed, model), each metric's mean over the
  seeds and its spread (``<metric>_spread``, SD over the seeds), and each model against
  the first seed by seed (``<metric>_paired_diff`` / ``_ci95_low`` / ``_ci95_high`` /
  ``_n`` / ``_n_larger`` / ``_n_smaller``); every header carries its unit;
* ``DIR/cases.csv``: one row per case, with its status and message;
* ``DIR/plots/*.png|svg`` and ``DIR/report.md``;
* ``DIR/study.json``: what this invocation ran, with timings.

A study is a sweep over speed x model x seed on the case engine (:mod:`pcsim.cases`):
the same command into the same ``DIR`` resumes, running only the cases not finished
(an interrupted study loses nothing); a part of the study (``--speed 40 --model rigid``)
runs those cases only; the tables cover every case present in ``DIR`` (older ones are
checked to have been run with the same configuration, else they are marked ``stale``).
Another study into the same ``DIR`` is refused unless ``overwrite``.
"""

from __future__ import annotations

from .run import fingerprint, run_study
from .spec import Case, Study, case_id, load_study

__all__ = ["Case", "Study", "case_id", "fingerprint", "load_study", "run_study"]
