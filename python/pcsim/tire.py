"""UA tire rig: the C++ UA tire law (``pcsim/tire/ua_tire.hpp``) on a test stand.

The law is Gim & Nikravesh's University of Arizona analytical tire model, the one of the
reference paper's §2.3 (Eqs. 19-26), with every max/abs/sign smoothed (widths in the params,
documented in the header). This module holds the parameter presets of the three tire kinds of
the monorail bogie (running, guide, stabilizing), each value with its basis, and sweeps that
return the characteristic curves as arrays, plus PNG plots of them.

Conventions (see the header): forces on the tire in the contact frame (x heading, z = surface
normal toward the wheel, y = z x x); ``slip_ratio`` S_s > 0 driving; ``slip_angle`` alpha with
tan(alpha) = Gim's lateral slip ratio, alpha > 0 giving F_y > 0; M_z about +z.

Guide and stabilizing tires use the same law with a horizontal normal. Their preload is only an
initial compression: mounted at ``radius - preload / K_z`` from the beam face, the law gives
F_z = preload there (:func:`preload_compression`).
"""

from __future__ import annotations

import copy
import os

import numpy as np

from . import _core

__all__ = [
    "PRESETS",
    "params",
    "basis",
    "evaluate",
    "static_deflection",
    "preload_compression",
    "sweep_slip",
    "sweep_slip_angle",
    "sweep_load",
    "plot_characteristics",
]

_G = 9.81
# Table 3: axle load 11000 kg on two running tires.
_RUNNING_LOAD = 11000.0 * _G / 2.0
_GUIDE_PRELOAD = 10.0e3

_SMOOTHING_BASIS = "smoothing width: see its comment in cpp/include/pcsim/tire/ua_tire.hpp"
_SMOOTHING = {
    "delta_eps": (1e-4, _SMOOTHING_BASIS),
    "force_eps": (10.0, _SMOOTHING_BASIS),
    "slip_eps": (1e-8, _SMOOTHING_BASIS),
    "ln_eps": (1e-4, _SMOOTHING_BASIS),
    "mu_eps": (1e-3, _SMOOTHING_BASIS),
    "speed_eps": (0.05, _SMOOTHING_BASIS),
    "max_rel_eps": (1e-3, _SMOOTHING_BASIS),
}

# Each entry: value (SI) and its basis. The paper gives only the diameters and the axle load.
PRESETS: dict[str, dict[str, tuple]] = {
    "running": {
        "radius": (0.503, "Table 3 of the paper: running-wheel diameter 1006 mm"),
        "K_z": (1.2e6, "assumed: monorail running tires are 1.0-1.5 MN/m radially; mid value "
                       "(45 mm static deflection under the Table 3 axle load)"),
        "C_z": (3.0e3, "assumed: a few percent of critical damping of an unsprung share of "
                       "~1 t on K_z (zeta = C / (2 sqrt(K m)) ~ 4 %)"),
        "K_s": (8.0e5, "assumed: ~15 x the static load (54 kN); pneumatic tires have a "
                       "longitudinal slip stiffness of 10-20 x their load"),
        "K_alpha": (4.0e5, "assumed: ~7.5 x the static load per rad; truck-size tires have "
                           "5-10 x their load per rad"),
        "K_gamma": (0.0, "assumed: running tires have no camber (model notes §2.4); off"),
        "camber": (False, "model notes §2.4: camber behind a switch, off for running tires"),
        "width": (0.28, "assumed: patch width of a truck-size tire of this diameter"),
        "mu_s": (0.8, "assumed: rubber on dry concrete, static 0.7-0.8 (upper value)"),
        "mu_d": (0.7, "assumed: rubber on dry concrete, sliding (lower value of 0.7-0.8)"),
        "slip_mu": (1.0, "Gim & Nikravesh: friction linear in the combined slip from static at "
                         "zero slip to sliding at full slip (|S| = 1)"),
        "rolling_resistance": (0.01, "assumed: truck tires on concrete 0.006-0.015"),
        **_SMOOTHING,
    },
    "guide": {
        "radius": (0.365, "Table 3 of the paper: guide-wheel diameter 730 mm"),
        "K_z": (8.0e5, "assumed: guide/stabilizing tires are 0.6-1.0 MN/m radially; mid value"),
        "C_z": (1.5e3, "assumed: same damping ratio reasoning as the running tire, lighter "
                       "mass share"),
        "K_s": (1.5e5, "assumed: ~15 x the preload (10 kN), as for the running tire"),
        "K_alpha": (7.5e4, "assumed: ~7.5 x the preload per rad, as for the running tire"),
        "K_gamma": (0.0, "assumed: camber off (switch)"),
        "camber": (False, "assumed: camber off (switch)"),
        "width": (0.2, "assumed: patch width of a tire of this size"),
        "mu_s": (0.8, "assumed: rubber on dry concrete, 0.7-0.8"),
        "mu_d": (0.7, "assumed: rubber on dry concrete, 0.7-0.8"),
        "slip_mu": (1.0, "Gim & Nikravesh's linear friction law (see running)"),
        "rolling_resistance": (0.01, "assumed: as the running tire"),
        **_SMOOTHING,
    },
}
# Table 3 gives the stabilizing wheel the guide wheel's diameter: same tire.
PRESETS["stabilizing"] = copy.deepcopy(PRESETS["guide"])
PRESETS["stabilizing"]["radius"] = (0.365, "Table 3 of the paper: stabilizing-wheel diameter 730 mm")

# Nominal loads of the presets (the load the sweeps use by default).
NOMINAL_LOAD = {
    "running": (_RUNNING_LOAD, "Table 3 of the paper: axle load 11000 kg over two tires"),
    "guide": (_GUIDE_PRELOAD, "assumed: preload keeping guide tires in contact; ~1/5 of a "
                              "running tire's load"),
    "stabilizing": (_GUIDE_PRELOAD, "assumed: as the guide tire"),
}


def params(preset: str = "running", **overrides) -> dict:
    """Parameter dict of a preset (values only), with overrides; validated by the core."""
    if preset not in PRESETS:
        raise ValueError(f"unknown tire preset {preset!r}; one of {sorted(PRESETS)}")
    p = {k: v for k, (v, _) in PRESETS[preset].items()}
    for k in overrides:
        if k not in p:
            raise ValueError(f"UaTireParams has no field {k!r}")
    p.update(overrides)
    _core.ua_tire_params(p)  # ValueError naming the field
    return p


def basis(preset: str = "running") -> dict:
    """The basis (provenance) of every value of a preset."""
    return {k: b for k, (_, b) in PRESETS[preset].items()}


def _resolve(p) -> dict:
    if p is None:
        return params("running")
    if isinstance(p, str):
        return params(p)
    return p


def evaluate(p=None, delta=0.0, delta_dot=0.0, slip_ratio=0.0, slip_angle=0.0, camber=0.0,
             rolling_speed=1.0) -> dict:
    """The law, element-wise over broadcast arrays: dict of arrays (Fz, Fx, Fy, Mz, My, Frr,
    l, ln, mu, mu_x, mu_y, S_alpha, slip, area)."""
    return _core.ua_tire(_resolve(p), delta, delta_dot, slip_ratio, slip_angle, camber,
                         rolling_speed)


def static_deflection(p, load: float) -> float:
    """Penetration at which the (smoothed) law gives F_z = load at rest (Newton on the law)."""
    p = _resolve(p)
    if not np.isfinite(load) or load <= 0:
        raise ValueError(f"load must be finite and > 0 (got {load})")
    d = load / p["K_z"]
    for _ in range(50):
        h = 1e-9 * max(d, 1e-6)
        f0 = float(evaluate(p, d)["Fz"]) - load
        df = (float(evaluate(p, d + h)["Fz"]) - float(evaluate(p, d - h)["Fz"])) / (2 * h)
        step = f0 / df
        d -= step
        if abs(step) < 1e-15 * max(d, 1e-6):
            break
    return d


def preload_compression(p, preload: float) -> float:
    """Initial compression of a preloaded (guide/stabilizing) tire: preload / K_z."""
    p = _resolve(p)
    if not np.isfinite(preload) or preload < 0:
        raise ValueError(f"preload must be finite and >= 0 (got {preload})")
    return preload / p["K_z"]


def _load_of(preset_or_params, load):
    if load is not None:
        return float(load)
    name = preset_or_params if isinstance(preset_or_params, str) else "running"
    return NOMINAL_LOAD[name][0]


def sweep_slip(p=None, load=None, slip_ratio=None, slip_angle=0.0, camber=0.0) -> dict:
    """F_x, F_y, M_z ... against the longitudinal slip ratio at a fixed load (at rest in z)."""
    load = _load_of(p, load)
    p = _resolve(p)
    s = np.linspace(-1.0, 1.0, 801) if slip_ratio is None else np.asarray(slip_ratio, float)
    d = static_deflection(p, load)
    out = evaluate(p, d, 0.0, s, slip_angle, camber)
    out.update(slip_ratio=s, delta=np.full_like(s, d), load=load)
    return out


def sweep_slip_angle(p=None, load=None, slip_angle=None, slip_ratio=0.0, camber=0.0) -> dict:
    """F_y, M_z ... against the slip angle (rad) at a fixed load."""
    load = _load_of(p, load)
    p = _resolve(p)
    a = np.radians(np.linspace(-20, 20, 801)) if slip_angle is None else np.asarray(slip_angle, float)
    d = static_deflection(p, load)
    out = evaluate(p, d, 0.0, slip_ratio, a, camber)
    out.update(slip_angle=a, delta=np.full_like(a, d), load=load)
    return out


def sweep_load(p=None, delta=None, slip_ratio=0.05, slip_angle=np.radians(2.0), camber=0.0,
               delta_dot=0.0, load=None) -> dict:
    """Outputs against the penetration, through lift-off, at fixed slips: F_z(delta) and the
    load dependence of the tangential forces. Default range: -0.2 to 2 x the static deflection
    under ``load`` (the preset's nominal load)."""
    load = _load_of(p, load)
    p = _resolve(p)
    if delta is None:
        d_nom = static_deflection(p, load)
        delta = np.linspace(-0.2 * d_nom, 2.0 * d_nom, 601)
    delta = np.asarray(delta, float)
    out = evaluate(p, delta, delta_dot, slip_ratio, slip_angle, camber)
    out.update(delta=delta)
    return out


def plot_characteristics(out_dir, p=None, load=None) -> list:
    """PNG curves of the law (F_x-S_s, F_y-alpha, M_z-alpha, F_z-delta, friction ellipse) in
    ``out_dir``; returns the file paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name = p if isinstance(p, str) else "running"
    load = _load_of(p, load)
    p = _resolve(p)
    os.makedirs(out_dir, exist_ok=True)
    paths = []

    def save(fig, fname):
        path = os.path.join(out_dir, fname)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    fig, ax = plt.subplots(figsize=(6, 4))
    for deg in (0.0, 2.0, 5.0):
        r = sweep_slip(p, load, slip_angle=np.radians(deg))
        ax.plot(r["slip_ratio"], r["Fx"] / 1e3, label=f"alpha = {deg:g} deg")
    ax.set(xlabel="slip ratio S_s", ylabel="F_x [kN]", title=f"{name}: F_x, F_z = {load/1e3:.1f} kN")
    ax.grid(True), ax.legend()
    save(fig, f"{name}_fx_slip.png")

    fig, ax = plt.subplots(figsize=(6, 4))
    for s in (0.0, 0.05, 0.1):
        r = sweep_slip_angle(p, load, slip_ratio=s)
        ax.plot(np.degrees(r["slip_angle"]), r["Fy"] / 1e3, label=f"S_s = {s:g}")
    ax.set(xlabel="slip angle [deg]", ylabel="F_y [kN]", title=f"{name}: F_y")
    ax.grid(True), ax.legend()
    save(fig, f"{name}_fy_alpha.png")

    fig, ax = plt.subplots(figsize=(6, 4))
    for f in (0.5, 1.0, 1.5):
        r = sweep_slip_angle(p, f * load)
        ax.plot(np.degrees(r["slip_angle"]), r["Mz"], label=f"F_z = {f * load / 1e3:.1f} kN")
    ax.set(xlabel="slip angle [deg]", ylabel="M_z [N m]", title=f"{name}: aligning moment")
    ax.grid(True), ax.legend()
    save(fig, f"{name}_mz_alpha.png")

    fig, ax = plt.subplots(figsize=(6, 4))
    r = sweep_load(p, load=load)
    ax.plot(r["delta"] * 1e3, r["Fz"] / 1e3, label="F_z")
    ax.plot(r["delta"] * 1e3, r["Fx"] / 1e3, label="F_x (S_s = 0.05)")
    ax.plot(r["delta"] * 1e3, r["Fy"] / 1e3, label="F_y (alpha = 2 deg)")
    ax.set(xlabel="penetration [mm]", ylabel="force [kN]", title=f"{name}: load / lift-off")
    ax.grid(True), ax.legend()
    save(fig, f"{name}_load.png")

    fig, ax = plt.subplots(figsize=(5, 5))
    d = static_deflection(p, load)
    for deg in (1, 2, 4, 8, 16):
        s = np.linspace(-1, 1, 401)
        o = evaluate(p, d, 0.0, s, np.radians(deg))
        ax.plot(o["Fx"] / 1e3, o["Fy"] / 1e3, label=f"alpha = {deg} deg")
    th = np.linspace(0, 2 * np.pi, 200)
    for mu in (p["mu_s"], p["mu_d"]):
        ax.plot(mu * load / 1e3 * np.cos(th), mu * load / 1e3 * np.sin(th), "k:", lw=0.8)
    ax.set(xlabel="F_x [kN]", ylabel="F_y [kN]", title=f"{name}: combined slip", aspect="equal")
    ax.grid(True), ax.legend(fontsize=7)
    save(fig, f"{name}_combined.png")
    return paths
