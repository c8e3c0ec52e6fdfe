"""The straddle-monorail car of the reference paper (section 2.5, Table 3): car body and two
bogies as rigid bodies, each bogie on 4 running, 4 guide and 2 stabilizing UA tires, two air
springs per bogie, a lateral damper and a traction link; constant forward speed (each body's
x follows x0 + v t through a driven joint, the other five motions are free).

World frame at t = 0: x along the track, y lateral (the busbar side is -y, so that the
collector on the bogie presses it in +y, the model notes' convention), z up; the running
surface (beam top) at z = 0, the beam faces at y = +-beam_width / 2. Parameter values and
their basis are in the ``[vehicle]`` section of the configuration schema (docs/config.md);
the tires use the presets of :mod:`pcsim.tire` with their basis.

Track irregularity: one sampled profile per (surface, side) from :mod:`pcsim.irregularity`,
read by each tire at its own x (delays follow from the geometry). Sign convention: running
surface profiles are heights (+z); guiding and stabilizing profiles are lateral positions
(+y) of the face, so the left (+y) face moves toward its wheel when the profile grows and the
right face moves away.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from . import tire as tire_presets
from ._bodies import box_inertia

__all__ = ["Vehicle", "add_vehicle", "tire_layout", "G"]

G = 9.81



@dataclass
class Vehicle:
    bodies: dict[str, int]
    tires: list[tuple[str, str, str, int]]  # (name, surface, side, tire index)
    masses: dict[str, float]
    weight: float
    heights: dict[str, float] = field(default_factory=dict)
    tire_x: dict[str, float] = field(default_factory=dict)  # tire name -> wheel x at t = 0


def tire_layout(p: Mapping[str, Any]):
    """Per bogie: (name, surface, side, x, y, z) of the wheel centres relative to the bogie's
    reference point on the track (beam top, beam centre line), at zero tire deflection minus
    the static/preload deflection."""
    rr = tire_presets.PRESETS["running"]["radius"][0]
    rg = tire_presets.PRESETS["guide"]["radius"][0]
    rs = tire_presets.PRESETS["stabilizing"]["radius"][0]
    half = p["beam_width"] / 2
    out = []
    for axle, sx in (("front", 0.5), ("rear", -0.5)):
        for side, sy in (("left", 1.0), ("right", -1.0)):
            out.append((f"running-{axle}-{side}", "running", side, sx * p["running_axle_distance"],
                        sy * p["running_tire_y"], rr))
    for axle, sx in (("front", 0.5), ("rear", -0.5)):
        for side, sy in (("left", 1.0), ("right", -1.0)):
            out.append((f"guiding-{axle}-{side}", "guiding", side, sx * p["guide_axle_distance"],
                        sy * (half + rg), p["guide_z"]))
    for side, sy in (("left", 1.0), ("right", -1.0)):
        out.append((f"stabilizing-{side}", "stabilizing", side, 0.0, sy * (half + rs),
                    p["stabilizing_z"]))
    return out


def add_vehicle(core, mbs, p: Mapping[str, Any], *, x0: float, speed: float,
                profiles: Mapping[tuple[str, str], Any] | None = None) -> Vehicle:
    """Car body and two bogies with their tires and suspension into multibody system `mbs`.

    `x0` is the car centre's x at t = 0; `profiles` maps (surface, side) to a sampled profile
    (``.x0``, ``.dx``, ``.values``; pcsim.irregularity.SampledProfile) in world x.
    """
    m_bogie = p["bogie_mass"]
    m_car = p["car_mass"] + p["payload"] - 2 * m_bogie
    if m_car <= 0:
        raise ValueError("vehicle.car_mass: car mass + payload must exceed the two bogies")
    weight = (m_car + 2 * m_bogie) * G
    W_tire = weight / 8  # static load of a running tire (4 per bogie, symmetric car)
    law = {k: tire_presets.params(k) for k in ("running", "guide", "stabilizing")}
    d_run = W_tire / law["running"]["K_z"]
    h_b, h_c, z_as = p["bogie_com_height"], p["car_com_height"], p["air_spring_z"]
    bodies: dict[str, int] = {}
    car = core.BodyParams()
    car.name = "car_body"
    car.mass = m_car
    car.inertia = box_inertia(m_car, p["car_length"], p["car_width"], p["car_height"])
    car.r0 = [x0, 0.0, h_c]
    car.v0 = [speed, 0.0, 0.0]
    bodies["car_body"] = mbs.add_body(car)
    J = core.JointType

    def drive(body, x):
        j = core.JointParams()
        j.name, j.type = f"drive_{body}", J.driven
        j.i, j.j = core.Marker(bodies[body], [0.0, 0.0, 0.0]), core.Marker(core.GROUND, [0.0, 0.0, 0.0])
        j.axis_j, j.offset, j.speed = [1.0, 0.0, 0.0], float(x), float(speed)
        mbs.add_joint(j)

    drive("car_body", x0)
    tires = []
    tire_x: dict[str, float] = {}
    for name, sx in (("front_bogie", 0.5), ("rear_bogie", -0.5)):
        xb = x0 + sx * p["bogie_distance"]
        b = core.BodyParams()
        b.name = name
        b.mass = m_bogie
        b.inertia = [p["bogie_inertia"][0], 0, 0, 0, p["bogie_inertia"][1], 0, 0, 0,
                     p["bogie_inertia"][2]]
        b.r0 = [xb, 0.0, h_b - d_run]
        b.v0 = [speed, 0.0, 0.0]
        bi = bodies[name] = mbs.add_body(b)
        drive(name, xb)
        for tname, surface, side, tx, ty, tz in tire_layout(p):
            kind = {"running": "running", "guiding": "guide", "stabilizing": "stabilizing"}[surface]
            t = core.TireParams()
            t.name = f"{name}_{tname}"
            t.law = core.ua_tire_params(law[kind])
            sgn = 1.0 if side == "left" else -1.0
            if surface == "running":
                t.wheel = core.Marker(bi, [tx, ty, tz - h_b])
                t.axis, t.normal, t.surface = [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], 0.0
            else:
                pre = p["guide_preload"] if surface == "guiding" else p["stabilizing_preload"]
                comp = pre / law[kind]["K_z"]
                # wheel centre placed `comp` closer to the face than its radius: the preload
                t.wheel = core.Marker(bi, [tx, ty - sgn * comp, tz - h_b + d_run])
                t.normal = [0.0, sgn, 0.0]
                t.surface = p["beam_width"] / 2  # n . p = half width on either face
                # spin axis vertical, oriented so that axis x normal = +x (travel)
                t.axis = [0.0, 0.0, -sgn]
            if profiles is not None and (surface, side) in profiles:
                pr = profiles[(surface, side)]
                vals = np.asarray(pr.values, dtype=float) * (1.0 if surface == "running" else sgn)
                t.profile = mbs.add_profile(float(pr.x0), float(pr.dx), vals)
            tires.append((t.name, surface, side, mbs.add_tire(t)))
            tire_x[t.name] = xb + tx
        # secondary suspension: air springs (bushings, preloaded with the car body's weight),
        # lateral damper and traction link between the car body and the bogie
        for side, sy in (("left", 1.0), ("right", -1.0)):
            f = core.ForceParams()
            f.name = f"{name}_air_spring_{side}"
            f.bushing = True
            f.i = core.Marker(bodies["car_body"], [xb - x0, sy * p["air_spring_y"], z_as - h_c])
            f.j = core.Marker(bi, [0.0, sy * p["air_spring_y"], z_as - h_b + d_run])
            f.k3 = [p["air_spring_k_horizontal"], p["air_spring_k_horizontal"], p["air_spring_k_vertical"]]
            f.c3 = [p["air_spring_c_horizontal"], p["air_spring_c_horizontal"], p["air_spring_c_vertical"]]
            f.preload3 = [0.0, 0.0, m_car * G / 4]
            mbs.add_force(f)
        lat = core.ForceParams()
        lat.name, lat.bushing = f"{name}_lateral_damper", True
        lat.i = core.Marker(bodies["car_body"], [xb - x0, 0.0, z_as - h_c])
        lat.j = core.Marker(bi, [0.0, 0.0, z_as - h_b + d_run])
        lat.c3 = [0.0, p["lateral_damper"], 0.0]
        mbs.add_force(lat)
        trac = core.ForceParams()
        trac.name, trac.bushing = f"{name}_traction_link", True
        trac.i = core.Marker(bodies["car_body"], [xb - x0, 0.0, p["traction_z"] - h_c])
        trac.j = core.Marker(bi, [0.0, 0.0, p["traction_z"] - h_b + d_run])
        trac.k3 = [p["traction_stiffness"], 0.0, 0.0]
        trac.c3 = [p["traction_damping"], 0.0, 0.0]
        mbs.add_force(trac)
    masses = {"car_body": m_car, "bogie": m_bogie}
    return Vehicle(bodies=bodies, tires=tires, masses=masses, weight=weight,
                   heights={"running_deflection": d_run}, tire_x=tire_x)
