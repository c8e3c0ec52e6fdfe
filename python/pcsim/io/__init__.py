"""Reading and writing pcsim output files.

* ``results.nc``: time series in NetCDF-3 (:func:`write_results`,
  :func:`read_results`), readable by any NetCDF tool without pcsim;
* ``summary.json``: run status, statistics, solver counters
  (:func:`write_summary`, :func:`read_summary`).

Both are written atomically (temporary file in the same directory, then
``os.replace``).  :mod:`pcsim.io.outdir` checks an output directory before a run
(writable, UTF-8 path, not holding other results).
"""

from .results import STATUSES, read_results, write_results
from .summary import read_summary, to_json_compatible, write_summary

__all__ = [
    "STATUSES",
    "read_results",
    "read_summary",
    "to_json_compatible",
    "write_results",
    "write_summary",
]
