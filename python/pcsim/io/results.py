"""Results file: NetCDF-3 (64-bit offset) written with ``scipy.io.netcdf_file``.

NetCDF-3 needs no extra dependency and opens without pcsim in any NetCDF
tool (``ncdump``, ncview, xarray, MATLAB, ...).  Layout:

* dimension ``time``; variable ``time`` (s, ``axis = "T"``);
* one float64 variable per signal over ``time`` (or ``time`` x
  ``<name>_index`` for 2-D signals such as the full state), each with
  ``units`` and ``long_name`` attributes;
* the contact point's position ``contact_x`` (when the run has one) is an auxiliary
  coordinate (CF Conventions §5): every other 1-D signal names it in its
  ``coordinates`` attribute, so xarray and CF tools offer the signals against the
  position along the busbar as well as against time;
* global attributes ``Conventions`` (``CF-1.8``), ``title``, ``source``,
  ``pcsim_version``, ``config`` (full TOML text), ``created`` (UTC, ISO 8601),
  ``status`` (``ok``/``failed``/``interrupted``), ``message``, the solver statistics as
  ``solver_<counter>`` (numbers; given with ``solver_stats``), plus any extra ones given.

Variable names follow CF (letters, digits, underscores): a signal name with a hyphen or
another character CF does not allow (the vehicle's tire names, e.g.
``car_front_bogie_guiding-front-left_Fy``) is written with underscores instead
(``car_front_bogie_guiding_front_left_Fy``), its original name kept in the variable's
``pcsim_name`` attribute.

Text attributes are stored as UTF-8 bytes (NetCDF-3 ``char``).
"""

from __future__ import annotations

import datetime as _dt
import numbers
import os
import re
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.io import netcdf_file

from ._atomic import atomic_path

__all__ = ["STATUSES", "CONVENTIONS", "POSITION", "cf_name", "read_results", "write_results"]

STATUSES = ("ok", "failed", "interrupted")
CONVENTIONS = "CF-1.8"
POSITION = "contact_x"  # the contact point's position, an auxiliary coordinate


def cf_name(name: str) -> str:
    """A signal name as a CF variable name (letters, digits, underscores): hyphens and the
    other characters NetCDF-3 allows but CF does not (``.@+``) become underscores."""
    return re.sub(r"[^A-Za-z0-9_]", "_", name)

# NetCDF-3 names: letter or underscore first, then letters, digits, _.@+-
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.@+-]*")


def _pcsim_version() -> str:
    try:
        from pcsim import __version__
    except ImportError:
        return "unknown"
    return str(__version__)


def _check_name(name: Any, what: str) -> str:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"{what}: invalid NetCDF name {name!r} "
                         "(use letters, digits and _.@+-, starting with a letter or _)")
    return name


def _attr_value(name: str, value: Any) -> Any:
    """Convert an attribute value to something netcdf_file writes faithfully."""
    if isinstance(value, str):
        return value.encode("utf-8")  # scipy itself would only accept ASCII
    if isinstance(value, bool):
        return np.int32(value)  # NetCDF-3 has no boolean type
    if isinstance(value, numbers.Integral):
        return np.int32(value) if -2**31 <= int(value) < 2**31 else np.float64(value)
    if isinstance(value, numbers.Real):
        return np.float64(value)
    raise ValueError(f"attrs[{name!r}]: unsupported attribute type {type(value).__name__}")


def write_results(path: str | os.PathLike, time: Any, signals: Mapping[str, Any],
                  units: Mapping[str, str], attrs: Mapping[str, Any] | None = None,
                  long_names: Mapping[str, str] | None = None,
                  solver_stats: Mapping[str, Any] | None = None) -> None:
    """Write a results file atomically (temporary file + ``os.replace``).

    Parameters
    ----------
    path : target file, conventionally ``results.nc``.
    time : 1-D array of output times in s.
    signals : name -> array of shape ``(len(time),)`` or ``(len(time), k)``.
    units : name -> unit string; required for every signal.
    attrs : global attributes (str, int or float).  ``status`` must be one of
        :data:`STATUSES` (default ``"ok"``); ``pcsim_version``, ``created``,
        ``config`` and ``message`` are filled in when missing.
    long_names : optional name -> description; defaults to the name with
        underscores replaced by spaces.
    solver_stats : the run's solver counters and timings, written as global
        attributes ``solver_<name>`` (numbers only; others are left out).
    """
    time = np.asarray(time, dtype=np.float64)
    if time.ndim != 1:
        raise ValueError(f"time: expected a 1-D array, got shape {time.shape}")
    n = time.shape[0]
    long_names = dict(long_names or {})

    arrays = {}
    original: dict[str, str] = {}
    for name, values in signals.items():
        _check_name(name, f"signals[{name!r}]")
        if name == "time":
            raise ValueError("signals['time']: name is reserved for the time axis")
        cf = cf_name(name)
        if cf in original:
            raise ValueError(f"signals[{name!r}]: is {cf!r} as a CF name, like "
                             f"signals[{original[cf]!r}]")
        original[cf] = name
        data = np.asarray(values, dtype=np.float64)
        if data.ndim not in (1, 2) or data.shape[0] != n:
            raise ValueError(f"signals[{name!r}]: expected shape ({n},) or ({n}, k) "
                             f"to match time, got {data.shape}")
        arrays[name] = data
    missing = [name for name in arrays if name not in units]
    if missing:
        raise ValueError(f"units: missing for signal(s) {', '.join(missing)}")
    extra = [name for name in units if name not in arrays]
    if extra:
        raise ValueError(f"units: given for unknown signal(s) {', '.join(map(str, extra))}")

    attributes: dict[str, Any] = {
        "Conventions": CONVENTIONS,
        "title": "pcsim run: pantograph - busbar (rigid catenary) contact simulation",
        "source": f"pcsim {_pcsim_version()}",
        "pcsim_version": _pcsim_version(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "status": "ok",
        "message": "",
        "config": "",
    }
    attributes.update(attrs or {})
    for key, value in (solver_stats or {}).items():
        if isinstance(value, numbers.Real):  # counters and timings; lists etc. left out
            attributes[f"solver_{key}"] = value
    if attributes["status"] not in STATUSES:
        raise ValueError(f"attrs['status']: must be one of {', '.join(STATUSES)}, "
                         f"got {attributes['status']!r}")
    encoded = {_check_name(k, f"attrs[{k!r}]"): _attr_value(k, v) for k, v in attributes.items()}

    with atomic_path(path) as tmp:
        nc = netcdf_file(tmp, "w", version=2)  # 64-bit offsets: files beyond 2 GiB
        try:
            for key, value in encoded.items():
                if key in vars(nc):  # e.g. 'variables': would clobber netcdf_file internals
                    raise ValueError(f"attrs[{key!r}]: name is reserved by scipy.io.netcdf_file")
                setattr(nc, key, value)
            # A fixed dimension of length 0 would be read as the record
            # dimension, so an empty run gets an (empty) unlimited one.
            nc.createDimension("time", n if n > 0 else None)
            var = nc.createVariable("time", "d", ("time",))
            var.units = b"s"
            var.long_name = b"time since the start of the run"
            var.axis = b"T"
            var[:] = time
            has_position = POSITION in arrays and arrays[POSITION].ndim == 1
            for name, data in arrays.items():
                cf = cf_name(name)
                dims: tuple[str, ...] = ("time",)
                if data.ndim == 2:
                    dims += (_check_name(f"{cf}_index", f"signals[{name!r}]"),)
                    nc.createDimension(dims[1], data.shape[1])
                var = nc.createVariable(cf, "d", dims)
                var.units = str(units[name]).encode("utf-8")
                var.long_name = str(long_names.get(name, name.replace("_", " "))).encode("utf-8")
                if cf != name:
                    var.pcsim_name = name.encode("utf-8")
                if has_position and data.ndim == 1 and name != POSITION:
                    var.coordinates = POSITION.encode("utf-8")
                if n > 0:
                    var[:] = data
        finally:
            nc.close()


def _decode(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.ndarray) and value.size == 1:
        return value.item()
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_results(path: str | os.PathLike, return_units: bool = False):
    """Read a results file.

    Returns ``(time, signals, attrs)``: the time array, a dict name -> array
    (native float64 copies) and the global attributes as Python str / int /
    float.  With ``return_units=True`` a fourth item, name -> unit, follows.
    """
    # mmap=False: arrays are copies and the file can be closed (and
    # replaced) while the caller still holds them.
    with netcdf_file(os.fspath(path), "r", mmap=False) as nc:
        # _attributes is scipy's (stable, long-standing) store of global attributes.
        attrs = {k: _decode(v) for k, v in nc._attributes.items()}
        time = np.array(nc.variables["time"].data, dtype=np.float64)
        signals, units = {}, {}
        for name, var in nc.variables.items():
            if name == "time":
                continue
            signals[name] = np.array(var.data, dtype=np.float64)
            units[name] = _decode(getattr(var, "units", b""))
    if return_units:
        return time, signals, attrs, units
    return time, signals, attrs
