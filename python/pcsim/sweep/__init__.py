"""Parameter sweeps: many cases of one base configuration, locally or on Dask distributed.

``pcsim sweep SWEEP.toml --out DIR`` (or :func:`run_sweep`) expands a sweep description
(:mod:`pcsim.config.sweep`: a base config plus axes of any parameter by its dotted name,
full factorial, zipped or an explicit list, crossed with seeds) into cases, runs those
``DIR`` does not hold yet on local processes or, with ``--scheduler``, on a running Dask
distributed scheduler, and writes

* ``DIR/cases/<id>/results.nc`` and ``summary.json`` per case (``<id>``: a hash of the
  case's parameter values; the ``summary.json`` records the configuration and metrics);
* ``DIR/catalog.csv``: one row per case (index, id, status, message, the swept
  parameters, the seed, the metrics), rewritten atomically as cases finish;
* ``DIR/paired.csv``: each parameter combination against the first, seed by seed (mean
  difference, 95 % Student-t interval, sign count; :mod:`pcsim.sweep.paired`);
* ``DIR/sweep.json``: what the last invocation did.

``pcsim sweep-plot DIR --x PARAM --y METRIC`` (or :func:`plot_sweep`) plots a metric
against a swept parameter with the spread over the seeds as a band.
"""

from .run import CATALOG, METRICS, run_sweep
from .spec import Sweep, SweepCase, case_hash, load_sweep
from .plot import plot_sweep, read_catalog

__all__ = ["CATALOG", "METRICS", "Sweep", "SweepCase", "case_hash", "load_sweep",
           "plot_sweep", "read_catalog", "run_sweep"]
