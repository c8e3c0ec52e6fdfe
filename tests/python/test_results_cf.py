"""Results files a MATLAB or pandas user opens at once (issue 13, item 7): CF attributes, the
contact position as a coordinate, solver statistics in the file, hyphen-free names, and
`pcsim export RUN --csv | --mat` with units in every CSV header."""

import csv
import subprocess
import sys

import numpy as np
import pytest
from scipy.io import loadmat, netcdf_file

from pcsim.io import read_results, write_results
from pcsim.io.export import csv_header, export_run, mat_name


def _write(path):
    t = np.arange(5) * 0.01
    signals = {"contact_force": 50.0 + t, "contact_x": 1.0 + 20.0 * t,
               "car_front_bogie_guiding-front-left_Fy": -t, "state": np.ones((5, 3))}
    units = {"contact_force": "N", "contact_x": "m",
             "car_front_bogie_guiding-front-left_Fy": "N", "state": "SI"}
    write_results(path, t, signals, units, attrs={"config": "[load]\n"},
                  solver_stats={"steps": 42, "wall_total": 0.5, "note": "text", "v": [1, 2]})
    return t, signals


def test_cf_attributes_coordinate_names_and_solver_stats(tmp_path):
    path = tmp_path / "results.nc"
    t, signals = _write(path)
    with netcdf_file(path, "r", mmap=False) as nc:
        assert nc.Conventions == b"CF-1.8"
        assert nc.solver_steps == 42 and nc.solver_wall_total == 0.5
        assert not hasattr(nc, "solver_note") and not hasattr(nc, "solver_v")  # numbers only
        v = nc.variables
        assert "car_front_bogie_guiding_front_left_Fy" in v
        assert not any("-" in name for name in v)
        assert v["car_front_bogie_guiding_front_left_Fy"].pcsim_name == \
            b"car_front_bogie_guiding-front-left_Fy"
        assert v["contact_force"].coordinates == b"contact_x"
        assert not hasattr(v["contact_x"], "coordinates")
        assert not hasattr(v["state"], "coordinates")  # 2-D
        assert v["time"].axis == b"T"
    t2, s2, attrs = read_results(path)
    assert np.array_equal(s2["car_front_bogie_guiding_front_left_Fy"],
                          signals["car_front_bogie_guiding-front-left_Fy"])
    assert attrs["solver_steps"] == 42


def test_names_equal_after_the_hyphen_change_are_refused(tmp_path):
    with pytest.raises(ValueError, match="as a CF name"):
        write_results(tmp_path / "r.nc", [0.0, 1.0], {"a-b": [1, 2], "a_b": [3, 4]},
                      {"a-b": "N", "a_b": "N"})


def test_export_csv_and_mat(tmp_path):
    path = tmp_path / "results.nc"
    t, signals = _write(path)
    res = export_run(tmp_path, to_csv=True, to_mat=True)
    assert res["left_out"] == ["state"]
    with open(res["csv"], newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time [s]", "contact_force [N]", "contact_x [m]",
                       "car_front_bogie_guiding_front_left_Fy [N]"]
    data = np.array(rows[1:], dtype=float)
    assert np.array_equal(data[:, 0], t) and np.array_equal(data[:, 1], signals["contact_force"])
    m = loadmat(res["mat"])
    assert np.array_equal(m["time"].ravel(), t)
    assert np.array_equal(m["car_front_bogie_guiding_front_left_Fy"].ravel(), -t)
    assert m["state"].shape == (5, 3)
    assert m["units"]["contact_force"][0, 0][0] == "N"
    assert "load" in m["attributes"]["config"][0, 0][0]
    assert csv_header("ratio", "-") == "ratio [1]" and mat_name("1a.b") == "v_1a_b"


def test_export_cli(tmp_path):
    _write(tmp_path / "results.nc")
    p = subprocess.run([sys.executable, "-m", "pcsim", "export", str(tmp_path), "--csv"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip().endswith("results.csv"), p.stderr
    p = subprocess.run([sys.executable, "-m", "pcsim", "export", str(tmp_path / "nope")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "--csv and/or --mat" in p.stderr
    p = subprocess.run([sys.executable, "-m", "pcsim", "export", str(tmp_path / "nope"),
                        "--mat"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "no results.nc" in p.stderr
