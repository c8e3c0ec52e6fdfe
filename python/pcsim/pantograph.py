"""The straddle-monorail pantograph of the reference paper (section 2.1, Figs. 1 and 3) as a
multibody system: base, lower frame, upper frame, support rod, steady rod, pantograph-head
base and strip base, the pantograph spring and the damping cylinder, in the rigid and the
rigid-flexible variant (support rod, lower frame, upper frame and steady rod flexible:
floating frame of reference with Craig-Bampton modes, see :mod:`pcsim.flexible`).

The collector works sideways: its linkage moves in the horizontal x-y plane (x along the
track, y toward the busbar; the revolute axes are vertical), so that the strip presses the
busbar laterally. A single-arm linkage turned on its side: the lower frame turns about A on
the base; the upper frame is hinged to it at the knee B and driven by the support rod D-E
(four-bar A-B-E-D); the head base turns about C at the upper frame's end, kept in
orientation by the steady rod F-G (parallelogram B-C-G-F); the strip base slides on the head
base along y on the head spring. The pantograph spring (a tension spring on a lever behind
A) lifts the frame; its preload is calibrated to the static contact force.

The paper's Table 1 (pantograph parameters) is missing from our copy (model notes 2.2): the
geometry, sections and masses are assumed values of a side collector of this size, each
with its basis in the ``[pantograph]`` section of the configuration schema
(docs/config.md).

Loops are closed without redundant constraints: five revolute joints (A, B, C, D, F) form a
tree that also fixes every body out of plane; the loop-closing joints E and G keep only the
two in-plane coincidence conditions (two point-in-plane rows each), so the mechanism has one
degree of freedom plus the strip's slide.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from . import flexible, multibody
from ._bodies import box_inertia

__all__ = ["PantographGeometry", "Pantograph", "geometry", "add_pantograph", "LINKS"]

# The four links that are flexible in the rigid-flexible variant (paper section 2.1).
LINKS = ("lower_frame", "upper_frame", "support_rod", "steady_rod")


@dataclass(frozen=True)
class PantographGeometry:
    """Points of the linkage in the base frame at the working position (m; x along track,
    y toward the busbar)."""

    A: np.ndarray   # lower frame pivot on the base
    B: np.ndarray   # knee (lower frame / upper frame)
    C: np.ndarray   # head-base pivot at the upper frame's end
    D: np.ndarray   # support rod pivot on the base
    E: np.ndarray   # support rod on the upper frame's extension beyond the knee
    F: np.ndarray   # steady rod on the lower frame (bracket at the knee)
    G: np.ndarray   # steady rod on the head base
    S: np.ndarray   # strip contact point
    spring_lever: np.ndarray
    spring_anchor: np.ndarray
    damper_arm: np.ndarray
    damper_base: np.ndarray

    def link_ends(self, name):
        return {"lower_frame": (self.A, self.B), "upper_frame": (self.E, self.C),
                "support_rod": (self.D, self.E), "steady_rod": (self.F, self.G)}[name]


def _v(x):
    return np.asarray(x, dtype=float)


def geometry(p: Mapping[str, Any]) -> PantographGeometry:
    """Linkage points from the ``[pantograph]`` parameters."""
    A = np.zeros(2)
    B, C, D = _v(p["knee"]), _v(p["head_pivot"]), _v(p["rod_base"])
    u = (B - C) / np.linalg.norm(B - C)
    E = B + p["upper_extension"] * u
    g = np.array([0.0, -p["head_drop"]])
    S = C + np.array([0.0, p["strip_height"]])
    return PantographGeometry(A=A, B=B, C=C, D=D, E=E, F=B + g, G=C + g, S=S,
                              spring_lever=_v(p["spring_lever"]),
                              spring_anchor=_v(p["spring_anchor"]),
                              damper_arm=_v(p["damper_arm"]), damper_base=_v(p["damper_base"]))


def _quat_z(angle):
    return [math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)]



@dataclass
class Pantograph:
    """What the builder added: body indices, links, the strip marker, the spring's index."""

    bodies: dict[str, int]
    links: dict[str, flexible.FlexibleLink | None]
    strip_marker: Any
    head_sensor: str
    spring_force: int
    geometry: PantographGeometry
    frames: dict[str, tuple] = field(default_factory=dict)  # link -> (mid-point, angle, length)

    def mode_tables(self) -> str:
        out = []
        for name, link in self.links.items():
            if link is not None:
                out.append(f"{name} (L = {link.length:.3f} m, m = {link.mass:.3f} kg)\n{link.mode_table()}")
        return "\n\n".join(out)


def _section(p, name):
    d, w = p[f"{name}_diameter"], p[f"{name}_wall"]
    try:
        return flexible.BeamSection.tube(d, w, E=p["E"], G=p["G"], rho=p["density"])
    except (ValueError, OverflowError) as exc:  # extreme sizes: name the config key
        raise ValueError(f"pantograph.{name}_diameter: the tube of diameter {d!r} m and wall "
                         f"{w!r} m has no usable section ({exc})") from None


@functools.lru_cache(maxsize=32)
def _beam_link(L: float, sec: flexible.BeamSection, n_elements: int, n_modes: int, kind: str,
               damping: float, stations: tuple) -> flexible.FlexibleLink:
    # A run builds the same links once per static solve of the preload calibration (17
    # times); the FE mesh and its modes are read, never changed, by the bodies made of them.
    link = flexible.beam_link(L, sec, n_elements=n_elements, n_modes=n_modes, kind=kind,
                              boundary_nodes=(0, -1), damping_ratio=damping, stations=stations)
    for a in vars(link).values():  # shared by every model built since: make that safe
        if isinstance(a, np.ndarray):
            a.flags.writeable = False
    return link


def add_pantograph(core, mbs, p: Mapping[str, Any], *, origin, mount=None, flexible_links=None,
                   stiffness_scale: float = 1.0) -> Pantograph:
    """Add the pantograph to multibody system `mbs` (a pcsim.multibody.System, or a
    ``_core.MultibodySystem``, wrapped in one), built through the public multibody API.
    `core` is kept for the callers of the earlier signature (``pcsim._core``).

    `origin` is the world position of the base frame's origin (point A) at t = 0; the base
    is welded to `mount` (a Marker on a vehicle body at that point) or to the ground.
    `flexible_links` overrides which links are flexible (default from ``p['model']``);
    `stiffness_scale` multiplies the links' E and G (convergence of the flexible model to the
    rigid one as the links stiffen).
    """
    geo = geometry(p)
    O = _v(origin)
    model = p["model"]
    if flexible_links is None:
        flexible_links = LINKS if model == "rigid-flexible" else ()
    for name in flexible_links:
        if name not in LINKS:
            raise ValueError(f"pantograph: unknown link {name!r}; flexible links are {LINKS}")

    def world(pt, dz=0.0):
        return [O[0] + pt[0], O[1] + pt[1], O[2] + dz]

    sy = multibody.System.wrap(mbs)
    links: dict[str, flexible.FlexibleLink | None] = {}
    frames: dict[str, tuple] = {}

    sy.rigid_body("base", p["base_mass"], box_inertia(p["base_mass"], 0.3, 0.2, 0.1),
                  position=world([0.0, 0.0]))
    for name in LINKS:
        P1, P2 = geo.link_ends(name)
        L = float(np.linalg.norm(P2 - P1))
        ang = math.atan2(P2[1] - P1[1], P2[0] - P1[0])
        mid = (P1 + P2) / 2
        frames[name] = (mid, ang, L)
        sec = _section(p, name)
        if stiffness_scale != 1.0:
            sec = flexible.BeamSection(E=sec.E * stiffness_scale, G=sec.G * stiffness_scale,
                                       rho=sec.rho, A=sec.A, Iy=sec.Iy, Iz=sec.Iz, J=sec.J)
        if name in flexible_links:
            stations = ()
            if name == "upper_frame":  # the knee B lies between E and C
                stations = (float(np.linalg.norm(geo.B - geo.E)),)
            link = _beam_link(L, sec, p["n_elements"], p["n_modes"], p["mode_kind"],
                              p["modal_damping"], stations)
            sy.flexible_body(name, link, position=world(mid), orientation=_quat_z(ang))
            links[name] = link
        else:
            m = sec.rho * sec.A * L
            sy.rigid_body(name, m, [sec.rho * (sec.Iy + sec.Iz) * L, 0, 0, 0, m * L * L / 12, 0,
                                    0, 0, m * L * L / 12],
                          position=world(mid), orientation=_quat_z(ang))
            links[name] = None
    sy.rigid_body("head_base", p["head_mass"],
                  box_inertia(p["head_mass"], p["strip_length"], 0.08, 0.10), position=world(geo.C))
    sy.rigid_body("strip_base", p["strip_mass"],
                  box_inertia(p["strip_mass"], p["strip_length"], 0.04, 0.06), position=world(geo.S))
    bodies = {k: sy.bodies[k] for k in ("base", *LINKS, "head_base", "strip_base")}

    def marker(body, pt):
        """Marker at base-frame point `pt` on `body` (nearest node + offset on a flexible link)."""
        if body in frames:
            mid, ang, L = frames[body]
            c, s = math.cos(ang), math.sin(ang)
            d = pt - mid
            loc = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], 0.0])
            link = links[body]
            if link is not None:
                n = link.node_at(loc[0] + L / 2)
                return sy.marker(body, (loc - link.node_x[n]).tolist(), n)
            return sy.marker(body, loc.tolist())
        ref = {"base": np.zeros(2), "head_base": geo.C, "strip_base": geo.S}[body]
        d = pt - ref
        return sy.marker(body, [d[0], d[1], 0.0])

    z = [0.0, 0.0, 1.0]
    ident = [1.0, 0.0, 0.0, 0.0]

    def joint(name, kind, bi, bj, pt, axis_j=z):
        sy.joint(name, kind, marker(bi, pt), marker(bj, pt), axis_i=z, axis_j=axis_j)

    if mount is None:
        mount = sy.marker(multibody.GROUND, world([0.0, 0.0]))
    sy.joint("base_mount", "fixed", sy.marker("base"), mount, rel_orientation=ident)
    joint("A", "revolute", "lower_frame", "base", geo.A)
    joint("B", "revolute", "upper_frame", "lower_frame", geo.B)
    joint("C", "revolute", "head_base", "upper_frame", geo.C)
    joint("D", "revolute", "support_rod", "base", geo.D)
    joint("F", "revolute", "steady_rod", "lower_frame", geo.F)
    for n, (bi, bj, pt) in {"E": ("support_rod", "upper_frame", geo.E),
                            "G": ("steady_rod", "head_base", geo.G)}.items():
        for k, ax in enumerate(([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])):
            joint(f"{n}{'xy'[k]}", "point_in_plane", bi, bj, pt, _in_plane_axis(bj, frames, ax))
    sy.joint("head_slide", "prismatic", marker("strip_base", geo.S), marker("head_base", geo.S),
             axis_j=[0.0, 1.0, 0.0], rel_orientation=ident)

    def force(name, bi, pi, bj, pj, k=0.0, c=0.0, preload=0.0):
        # the free length is the working position's: the preload acts there
        return sy.spring_damper(name, marker(bi, pi), marker(bj, pj), stiffness=k, damping=c,
                                preload=preload, free_length=float(np.linalg.norm(pi - pj)))

    spring = force("pantograph_spring", "lower_frame", geo.spring_lever, "base", geo.spring_anchor,
                   k=p["spring_stiffness"], preload=p["spring_preload"])
    force("damping_cylinder", "lower_frame", geo.damper_arm, "base", geo.damper_base,
          c=p["damper_damping"])
    # head spring along y between head base and strip base, compressed by the nominal force
    hs = geo.C + np.array([0.0, -0.01])
    force("head_spring", "strip_base", geo.S, "head_base", hs, k=p["head_spring_stiffness"],
          c=p["head_spring_damping"], preload=-p["static_contact_force"])
    sensor = "head"
    sy.sensor(sensor, marker("head_base", geo.C))
    sy.sensor("strip", marker("strip_base", geo.S))
    return Pantograph(bodies=bodies, links=links, strip_marker=marker("strip_base", geo.S),
                      head_sensor=sensor, spring_force=spring, geometry=geo, frames=frames)


def _in_plane_axis(body, frames, ax):
    """A world in-plane direction expressed in `body`'s frame (links are rotated about z)."""
    if body not in frames:
        return ax
    ang = frames[body][1]
    c, s = math.cos(ang), math.sin(ang)
    return [c * ax[0] + s * ax[1], -s * ax[0] + c * ax[1], 0.0]
