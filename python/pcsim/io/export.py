"""``pcsim export RUN --csv | --mat``: a run's results for a spreadsheet, pandas or MATLAB.

* CSV (``results.csv``): one column per 1-D signal, the unit in each header as
  ``name [unit]`` (``time [s]`` first), full float precision (``repr``); 2-D signals
  (the state vector) are left out and named in the return value.
* MAT (``results.mat``, ``scipy.io.savemat``, MATLAB 5 format): one variable per signal
  (2-D ones too), ``time``, a struct ``units`` (signal -> unit) and a struct
  ``attributes`` (the file's global attributes: config, status, solver statistics).
  MATLAB names allow letters, digits and underscores only, up to 63 characters: other
  characters become underscores.
"""

from __future__ import annotations

import csv
import os
import re
from typing import Any

import numpy as np

from ._atomic import atomic_path
from .results import read_results

__all__ = ["export_run", "csv_header", "mat_name"]

_MAT_BAD = re.compile(r"[^A-Za-z0-9_]")


def csv_header(name: str, unit: str) -> str:
    """``name [unit]``; dimensionless quantities (unit ``-`` or ``1`` or empty) as ``name [1]``."""
    return f"{name} [{unit if unit and unit != '-' else '1'}]"


def mat_name(name: str) -> str:
    """A MATLAB variable or field name for ``name`` (letters, digits, _, <= 63 long,
    starting with a letter)."""
    out = _MAT_BAD.sub("_", name)
    if not out[:1].isalpha():
        out = "v_" + out
    return out[:63]


def _results_path(run: str) -> str:
    path = os.path.join(run, "results.nc") if os.path.isdir(run) else run
    if not os.path.exists(path):
        raise FileNotFoundError(f"{run}: no results.nc (a `pcsim run` output directory or "
                                "its results.nc)")
    return path


def export_run(run: str | os.PathLike, *, to_csv: bool = False, to_mat: bool = False,
               out_dir: str | None = None) -> dict[str, Any]:
    """Export the results of ``run`` (a run directory or its results.nc) next to it (or
    into ``out_dir``).  Returns ``{"csv": path | None, "mat": path | None,
    "left_out": [2-D signals not in the CSV]}``."""
    if not (to_csv or to_mat):
        raise ValueError("export: choose --csv and/or --mat")
    path = _results_path(os.fspath(run))
    t, signals, attrs, units = read_results(path, return_units=True)
    out_dir = out_dir or os.path.dirname(os.path.abspath(path))
    os.makedirs(out_dir, exist_ok=True)
    result: dict[str, Any] = {"csv": None, "mat": None, "left_out": []}
    if to_csv:
        cols = [n for n, v in signals.items() if v.ndim == 1]
        result["left_out"] = [n for n, v in signals.items() if v.ndim != 1]
        target = os.path.join(out_dir, "results.csv")
        with atomic_path(target) as tmp:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                w = csv.writer(fh, lineterminator="\n")
                w.writerow([csv_header("time", "s")] + [csv_header(n, units.get(n, ""))
                                                         for n in cols])
                data = np.column_stack([t] + [signals[n] for n in cols]) if t.size else \
                    np.zeros((0, len(cols) + 1))
                for row in data:
                    w.writerow([repr(float(v)) for v in row])
        result["csv"] = target
    if to_mat:
        from scipy.io import savemat

        names: dict[str, str] = {}
        for n in signals:
            m = mat_name(n)
            if m in names.values() or m in ("time", "units", "attributes"):
                raise ValueError(f"export: signals {n!r} and another map to the MATLAB name {m!r}")
            names[n] = m
        mdict: dict[str, Any] = {"time": t}
        mdict.update({names[n]: v for n, v in signals.items()})
        mdict["units"] = {names[n]: units.get(n, "") for n in signals} | {"time": "s"}
        mdict["attributes"] = {mat_name(k): v for k, v in attrs.items()}
        target = os.path.join(out_dir, "results.mat")
        with atomic_path(target) as tmp:
            with open(tmp, "wb") as fh:
                savemat(fh, mdict, long_field_names=True, do_compression=True,
                        oned_as="column")
        result["mat"] = target
    return result
