"""Model assembly: validated configuration -> C++ components -> IDA+KLU run.

Nothing here runs inside the residual: Python builds the model once, the C++ core integrates
it with the GIL released, and Python is called back only at output times (progress).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from . import _core, multibody, solver
from .config.parameters import end_time
from .config.schema import Values

__all__ = ["SimulationResult", "build_model", "solver_options", "simulate", "busbar_nodes"]


@dataclass
class SimulationResult:
    """Time histories and solver facts of one run (also of a failed or interrupted one)."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    descriptions: dict[str, str]
    stats: dict[str, Any]
    status: str  # "ok" | "failed" | "interrupted"
    message: str
    wall_time: float
    events: list[tuple[float, str, str]] = field(default_factory=list)
    states: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _values(cfg: Any) -> Mapping[str, Mapping[str, Any]]:
    return cfg.to_dict() if hasattr(cfg, "to_dict") else cfg


def busbar_nodes(b: Mapping[str, Any]) -> np.ndarray:
    """Mesh nodes: `elements_per_span` equal elements in each of `n_spans` spans."""
    n = b["n_spans"] * b["elements_per_span"]
    return np.linspace(0.0, b["n_spans"] * b["span_length"], n + 1)


def _busbar_params(b: Mapping[str, Any], load: Mapping[str, Any] | None = None,
                   brackets: tuple[float, float, np.ndarray] | None = None
                   ) -> _core.BusbarParams:
    """`brackets`: the bracket line (x0, dx, lateral positions) the busbar hangs on, see
    bracket_line; None: brackets fixed in space."""
    p = _core.BusbarParams()
    n_spans = b["n_spans"]
    w = b.get("window_spans", 0)
    windowed = load is not None and 0 < w < n_spans
    if windowed:  # the mesh is the window; it starts where it keeps `lag` behind the load
        n_spans = w
        span, lag, step = b["span_length"], b["window_lag_spans"], b["window_shift_spans"]
        total = b["n_spans"] * span
        shift = step * span
        k = max(0, int(np.floor((load["x0"] - lag * span) / shift)))
        start = min(k * shift, (b["n_spans"] - w) // step * shift)
        win = _core.BusbarWindow()
        win.enabled = True
        win.x0, win.speed = load["x0"], load["speed"]
        win.start, win.shift_length, win.lag = start, shift, lag * span
        win.max_shifts = max(0, int(np.floor((total - w * span - start) / shift + 1e-9)))
        win.sponge_back = win.sponge_front = b["window_sponge_spans"] * span
        win.sponge_damping = b["window_sponge_damping"]
        win.static_end_length = b["window_static_end_spans"] * span
        win.line_length = total
        p.window = win
    p.node_x = busbar_nodes({**b, "n_spans": n_spans}).tolist()
    p.EI = b["EI"]
    p.mass_per_length = b["mass_per_length"]
    p.rayleigh_alpha = b["rayleigh_alpha"]
    p.rayleigh_beta = b["rayleigh_beta"]
    p.left_end = getattr(_core.BeamEnd, b["left_end"])
    p.right_end = getattr(_core.BeamEnd, b["right_end"])
    supports = []
    for i in range(n_spans + 1):
        s = _core.BusbarSupport()
        s.x = i * b["span_length"]
        s.stiffness = b["support_stiffness"]
        s.damping = b["support_damping"]
        s.mass = b["support_mass"]
        s.rotational_stiffness = b["support_rotational_stiffness"]
        s.rigid = bool(b["rigid_supports"])
        supports.append(s)
    p.supports = supports
    p.probes = [float(x) for x in b["probes"]]
    if brackets is not None:
        line = _core.BracketLine()
        line.x0, line.dx = float(brackets[0]), float(brackets[1])
        line.y = [float(y) for y in brackets[2]]
        p.brackets = line
    if b.get("modal_cutoff_hz", 0.0) > 0:
        from .busbar_modes import modal_form  # here: an FE run never imports SciPy
        modes = modal_form(p, b["modal_cutoff_hz"])
        modes.exact_jacobian = b["modal_jacobian"] == "full"  # see busbar.modal_jacobian
        p.modes = modes
    return p


def _contact_params(c: Mapping[str, Any], gap0: float | None = None) -> _core.ContactParams:
    p = _core.ContactParams()
    p.stiffness, p.damping = c["stiffness"], c["damping"]
    p.gap0 = c["gap0"] if gap0 is None else gap0
    return p


def _user_builder(path: str, source: str | None):
    """build(system, p, origin, strip, mount) of the user's collector file (pantograph.model
    = 'file'), the path relative to the config file's directory."""
    import importlib.util
    import os

    if not os.path.isabs(path) and source and os.path.exists(source):
        path = os.path.join(os.path.dirname(os.path.abspath(source)), path)
    if not os.path.isfile(path):
        raise ValueError(f"pantograph.model_file: no such file {path!r}")
    spec = importlib.util.spec_from_file_location("pcsim_user_pantograph", path)
    mod = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(mod)
    except Exception as exc:  # the user's code: report it under the key
        raise ValueError(f"pantograph.model_file: {path!r} failed to load: {exc}") from exc
    if not callable(getattr(mod, "build", None)):
        raise ValueError(f"pantograph.model_file: {path!r} defines no build(system, p, origin, "
                         "strip, mount)")
    return mod.build


def _pantograph(core, sy, p, origin, mount=None, **kw):
    """The [pantograph] section's collector: the built-in one, or the user's file."""
    from .pantograph import add_pantograph, geometry

    if p["model"] != "file":
        try:
            return add_pantograph(core, sy, p, origin=origin, mount=mount, **kw)
        except ValueError as exc:
            if mount is None or not str(exc).startswith("joint 'base_mount'"):
                raise
            # the bogie's static position is where the base is welded: with absurd masses
            # or tire stiffnesses it is not representable (float spacing of a huge sag)
            raise ValueError(f"vehicle: the pantograph's base cannot be welded to the front "
                             f"bogie at its static position ({exc}); check the vehicle's "
                             f"masses and tire stiffnesses") from None
    if kw:
        raise ValueError(f"pantograph.model = 'file': options {sorted(kw)} apply to the "
                         "built-in pantograph only")
    geo = geometry(p)
    sy = multibody.System.wrap(sy)
    strip = [origin[0] + geo.S[0], origin[1] + geo.S[1], origin[2]]
    build = _user_builder(p["model_file"], p.get("_source"))
    marker = build(sy, p, origin=list(origin), strip=strip, mount=mount)
    if not isinstance(marker, _core.Marker) or marker.body == _core.GROUND:
        raise ValueError("pantograph.model_file: build() must return the strip's contact "
                         "marker (System.marker on a body)")
    from types import SimpleNamespace
    return SimpleNamespace(strip_marker=marker, system=sy)


def _add_pantograph(model: _core.Model, beam: Any, v: Mapping[str, Mapping[str, Any]],
                    preload: float | None = None, source: str | None = None, **kw: Any):
    """Pantograph on a fixed base whose strip touches the busbar at load.x0 at t = 0; the
    busbar surface is at y = strip height + contact.gap0 (touching by default)."""
    from .pantograph import geometry

    p = dict(v["pantograph"], _source=source)  # _source: where model_file is relative to
    if preload is not None:
        p["spring_preload"] = preload
    geo = geometry(p)
    mbs = model.add_multibody("panto", [0.0, 0.0, -9.81])
    origin = [v["load"]["x0"] - geo.S[0], 0.0, 0.0]
    panto = _pantograph(_core, mbs, p, origin=origin, **kw)
    contact = _contact_params(v["contact"], gap0=geo.S[1] + v["contact"]["gap0"])
    model.add_marker_contact("contact", beam, mbs, panto.strip_marker, v["load"]["x0"],
                             v["load"]["speed"], contact)
    return mbs, panto


_PROFILE_MARGIN = 1.0  # m; assumed: more than any tire's static x shift or contact patch


def track_profiles(v: Mapping[str, Mapping[str, Any]], x_car0: float, travel: float):
    """The sampled irregularity profiles per (surface, side) for the car's travel."""
    from . import irregularity as irr

    t = v["track"]
    deterministic = t["span_sag"] != 0 or t["span_lateral"] != 0 or t["joint_step"] != 0
    if (t["spectrum"] == "none" or t["scale"] == 0.0) and not deterministic:
        return None
    surfaces = ("running", "guiding", "stabilizing")
    if t["spectrum"] == "table2":
        spectra = {s: irr.table2_spectrum(s, alpha_unit=t["alpha_unit"]) for s in surfaces}
    else:  # 'none' with deterministic parts only: a random part scaled to zero below
        spectra = {s: irr.iso8608_spectrum(t["iso_class"]) for s in surfaces}
    scale = 0.0 if t["spectrum"] == "none" else t["scale"]
    span = t["beam_span"]
    # deterministic parts on top of the random ones (span_deflection is a sag: -amp sin)
    extra = {
        "running": lambda x: (irr.span_deflection(x, t["span_sag"], spacing=span)
                              + irr.joint_irregularity(x, step=t["joint_step"], spacing=span)),
        "guiding": lambda x: irr.span_deflection(x, t["span_lateral"], spacing=span),
        "stabilizing": lambda x: irr.span_deflection(x, t["span_lateral"], spacing=span),
    }
    veh = v["vehicle"]
    tires = irr.monorail_tires(veh["bogie_distance"], veh["running_axle_distance"],
                               veh["guide_axle_distance"])
    # a profile holds at least two of its longest wavelengths (the generator's resolution),
    # and starts a whole number of samples behind the rearmost tire: beyond its ends a profile
    # continues flat, a slope kink no tire may sit on (the static solve cycled on it)
    travel = max(travel, 2.0 / t["n_min"])
    margin = t["dx"] * np.ceil(_PROFILE_MARGIN / t["dx"])
    x_car0, travel = x_car0 - margin, travel + margin
    track = irr.generate_track(spectra, tires, travel=travel, dx=t["dx"], n_min=t["n_min"],
                               n_max=t["n_max"], seed=t["seed"], s0=x_car0, method=t["method"],
                               width_psd_ratio=t["width_psd_ratio"])
    out = {}
    for (surface, side), p in track.profiles.items():
        # each surface's random part from the same seed whichever others are on, so that a
        # path run alone is the same realisation as in the full run
        s = scale if surface in t["rough_surfaces"] else 0.0
        values = p.values * s + np.asarray(extra[surface](p.x), dtype=float)
        out[(surface, side)] = irr.SampledProfile(p.x0, p.dx, values, p.name)
    return out


def bracket_line(v: Mapping[str, Mapping[str, Any]], profiles) -> tuple[float, float, np.ndarray] | None:
    """Lateral position of the busbar's insulator brackets along the line: the track beam's
    lateral geometry at the busbar's height (vehicle.pantograph_z), or None when the busbar is
    fixed in space (track_beam.busbar_mounting = 'fixed') or the track is smooth.

    The beam's cross-section is rigid in its plane (0.85 m x 1.5 m of concrete), so the part
    common to the left and right faces of a surface (generate_faces' alignment a(x) plus the
    deterministic bow) is a displacement of the section, which carries the bolted brackets;
    the width term (left minus right) is each face's own roughness and stays local. Between
    the guiding (vehicle.guide_z) and stabilizing (vehicle.stabilizing_z) levels the section
    moves as a rigid line: its lateral shift at the busbar's height is interpolated (or
    extrapolated) linearly between the two surfaces' alignments. Outside the sampled
    profiles the end values continue (the profiles cover the car's travel; the brackets
    behind its start are flat)."""
    if v["track_beam"]["busbar_mounting"] == "fixed" or profiles is None:
        return None
    veh = v["vehicle"]
    lateral = [profiles[(s, side)] for s in ("guiding", "stabilizing") for side in ("left", "right")]
    dx = min(p.dx for p in lateral)  # the profiles' own grid (the run's: track.dx)
    x0 = min(p.x0 for p in lateral)
    x1 = max(p.x_end for p in lateral)
    x = x0 + dx * np.arange(int(np.floor((x1 - x0) / dx + 1e-9)) + 1)

    def alignment(surface):
        faces = [profiles[(surface, side)] for side in ("left", "right")]
        return 0.5 * sum(p.evaluate(np.clip(x, p.x0, p.x_end)) for p in faces)

    z_g, z_s, z_b = veh["guide_z"], veh["stabilizing_z"], veh["pantograph_z"]
    a_g, a_s = alignment("guiding"), alignment("stabilizing")
    y = a_s + (a_g - a_s) * (z_b - z_s) / (z_g - z_s)
    return float(x0), float(dx), y


def _vehicle_start(v: Mapping[str, Mapping[str, Any]]) -> tuple[float, float]:
    """Pantograph base x and car centre x at t = 0 (the strip at load.x0)."""
    from .pantograph import geometry

    geo = geometry(dict(v["pantograph"]))
    x_base = v["load"]["x0"] - geo.S[0]
    return x_base, x_base - v["vehicle"]["pantograph_x"] - v["vehicle"]["bogie_distance"] / 2


def vehicle_track(v: Mapping[str, Mapping[str, Any]]):
    """The irregularity profiles the car's tires read over the run, or None (smooth)."""
    _, x_car0 = _vehicle_start(v)
    travel = v["load"]["speed"] * end_time(Values(v)) + 1.0
    return track_profiles(v, x_car0, travel)


def _add_vehicle(model: _core.Model, beam: Any, v: Mapping[str, Mapping[str, Any]],
                 profiles, preload: float | None = None, at_rest: bool = False,
                 source: str | None = None, **kw: Any):
    """Car with the pantograph on its front bogie; the strip touches the busbar at load.x0.
    `at_rest`: the same model with zero speed (its static equilibrium is the start state of
    the moving one, see simulate)."""
    from .pantograph import geometry
    from .vehicle import add_vehicle

    p = dict(v["pantograph"], _source=source)  # _source: where model_file is relative to
    if preload is not None:
        p["spring_preload"] = preload
    veh = v["vehicle"]
    geo = geometry(p)
    load = v["load"]
    x_base, x_car0 = _vehicle_start(v)
    mbs = model.add_multibody("car", [0.0, 0.0, -9.81])
    sy = multibody.System.wrap(mbs, model)  # car and pantograph: one system, by name
    speed = 0.0 if at_rest else load["speed"]
    car = add_vehicle(_core, sy, veh, x0=x_car0, speed=speed, profiles=profiles)
    origin = [x_base, veh["busbar_y"] - geo.S[1], veh["pantograph_z"]]
    bogie = car.bodies["front_bogie"]
    xb = x_car0 + veh["bogie_distance"] / 2
    zb = veh["bogie_com_height"] - car.heights["running_deflection"]
    assert sy.bodies["front_bogie"] == bogie
    mount = sy.marker("front_bogie", [origin[0] - xb, origin[1], origin[2] - zb])
    panto = _pantograph(_core, sy, p, origin=origin, mount=mount, **kw)
    contact = _contact_params(v["contact"], gap0=veh["busbar_y"] + v["contact"]["gap0"])
    model.add_marker_contact("contact", beam, mbs, panto.strip_marker, load["x0"], speed, contact)
    if v["track_beam"]["model"] == "flexible":
        _add_girders(model, beam, mbs, car, v, speed)
    return mbs, panto, car


def girder_properties(v: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, float]]:
    """Mass per length, bending stiffness and Rayleigh coefficients of the girders, per
    plane ('z' vertical, 'y' lateral): a solid rectangle vehicle.beam_width x
    track_beam.girder_height, damping ratio matched at the first and third modes of a simply
    supported span, f_n = (n pi / L)^2 sqrt(EI / m) / (2 pi)."""
    tb = v["track_beam"]
    b, h, L = v["vehicle"]["beam_width"], tb["girder_height"], v["track"]["beam_span"]
    m = tb["density"] * b * h
    out = {}
    for plane, I in (("z", b * h ** 3 / 12), ("y", h * b ** 3 / 12)):
        EI = tb["youngs_modulus"] * I
        w1, w3 = ((n * np.pi / L) ** 2 * np.sqrt(EI / m) for n in (1, 3))
        z = tb["damping_ratio"]
        out[plane] = {"mass_per_length": m, "EI": EI, "f1": w1 / (2 * np.pi),
                      "rayleigh_alpha": 2 * z * w1 * w3 / (w1 + w3),
                      "rayleigh_beta": 2 * z / (w1 + w3)}
    return out


def girder_params(v: Mapping[str, Mapping[str, Any]], k: int, plane: str) -> _core.BusbarParams:
    """Girder K (from x = K beam_span) in bending plane 'z' or 'y': Hermite beam elements,
    free ends on the bearing springs, probe at midspan (track_beam.girder_probes)."""
    tb = v["track_beam"]
    L = v["track"]["beam_span"]
    pr = girder_properties(v)[plane]
    kb = tb["bearing_stiffness_vertical" if plane == "z" else "bearing_stiffness_lateral"]
    p = _core.BusbarParams()
    p.node_x = list(np.linspace(k * L, (k + 1) * L, tb["elements_per_girder"] + 1))
    p.EI, p.mass_per_length = pr["EI"], pr["mass_per_length"]
    p.rayleigh_alpha, p.rayleigh_beta = pr["rayleigh_alpha"], pr["rayleigh_beta"]
    p.left_end = p.right_end = _core.BeamEnd.free
    bearings = []
    for x in (k * L, (k + 1) * L):
        s = _core.BusbarSupport()
        s.x, s.stiffness = x, kb
        bearings.append(s)
    p.supports = bearings
    p.probes = [(k + 0.5) * L] if tb["girder_probes"] else []
    return p


def girder_range(v: Mapping[str, Mapping[str, Any]]) -> range:
    """Indices K of the girders [K L, (K + 1) L] the car's tires cross during the run (and
    those under the busbar)."""
    L = v["track"]["beam_span"]
    veh = v["vehicle"]
    _, x_car0 = _vehicle_start(v)
    reach = veh["bogie_distance"] / 2 + max(veh["running_axle_distance"],
                                            veh["guide_axle_distance"]) / 2
    travel = v["load"]["speed"] * end_time(Values(v))
    lo = min(x_car0 - reach, 0.0)
    hi = max(x_car0 + reach + travel, busbar_length_of(v))
    return range(int(np.floor(lo / L)), int(np.ceil(hi / L - 1e-9)))


def busbar_length_of(v: Mapping[str, Mapping[str, Any]]) -> float:
    return v["busbar"]["n_spans"] * v["busbar"]["span_length"]


def _add_girders(model: _core.Model, beam: Any, mbs: Any, car: Any,
                 v: Mapping[str, Mapping[str, Any]], speed: float) -> None:
    planes: dict[str, list] = {"z": [], "y": []}
    for k in girder_range(v):
        for plane in ("z", "y"):
            planes[plane].append(model.add_busbar(f"girder_{plane}_{k}", girder_params(v, k, plane)))
    links = []
    for name, surface, side, index in car.tires:
        g = _core.GirderTire()
        g.tire, g.x0, g.speed = index, car.tire_x[name], speed
        if surface == "running":
            g.plane, g.sign = 0, 1.0
        else:  # the face's normal points away from the beam: +y on the left face
            g.plane, g.sign = 1, 1.0 if side == "left" else -1.0
        links.append(g)
    carried = beam if v["track_beam"]["busbar_mounting"] == "beam" else None
    model.add_girder_coupling("girders", planes["z"], planes["y"], mbs, links, carried)


_RUN_TRACK = object()  # build_model's default: the track of the config's own run


def build_model(cfg: Any, preload: float | None = None, at_rest: bool = False,
                track: Any = _RUN_TRACK, **kw: Any) -> _core.Model:
    """The C++ model described by a validated configuration (not yet finalized). For the
    multibody pantograph, `preload` overrides pantograph.spring_preload; for the vehicle,
    `at_rest` builds it with zero speed, `track` gives its irregularity profiles (default: those
    of the run, vehicle_track; the preload calibration places the car at other positions on
    the same track)."""
    v = _values(cfg)
    model = _core.Model()
    load = v["load"]
    if load["kind"] == "vehicle":
        profiles = vehicle_track(v) if track is _RUN_TRACK else track
        beam = model.add_busbar("busbar", _busbar_params(v["busbar"], load,
                                                         bracket_line(v, profiles)))
        _add_vehicle(model, beam, v, profiles, preload, at_rest=at_rest,
                     source=getattr(cfg, "source", None), **kw)
        return model
    beam = model.add_busbar("busbar", _busbar_params(v["busbar"], load))
    if load["kind"] == "pantograph":
        _add_pantograph(model, beam, v, preload, source=getattr(cfg, "source", None), **kw)
        return model
    if load["kind"] == "moving_force":
        model.add_moving_force("load", beam, load["x0"], load["speed"], load["force"])
    elif load["kind"] == "oscillator":
        o = v["oscillator"]
        p = _core.OscillatorParams()
        p.masses = list(o["masses"])
        p.stiffness = list(o["stiffness"])
        p.damping = list(o["damping"])
        p.static_force = list(o["static_force"])
        p.x0 = load["x0"]
        p.speed = load["speed"]
        osc = model.add_oscillator("pantograph", p)
        model.add_contact("contact", beam, osc, _contact_params(v["contact"]))
    else:  # the schema forbids this; keep the error explicit anyway
        raise ValueError(f"load.kind: unknown load kind {load['kind']!r}")
    return model


def solver_options(cfg: Any) -> _core.SolverOptions:
    """The run's solver options: the config's ``[solver]`` section through pcsim.solver (the
    one source of the defaults, shared with pcsim.multibody)."""
    v = _values(cfg)
    return solver.options(v["solver"], multibody=v["load"]["kind"] in ("pantograph", "vehicle"),
                          t_end=end_time(Values(v)),  # t_end = 0: until the load leaves
                          output_interval=v["simulation"]["output_interval"],
                          store_states=bool(v.get("output", {}).get("state", False)))


def moving_start_state(model: _core.Model, y_rest: np.ndarray, speed: float) -> np.ndarray:
    """The rest state with every multibody body's forward velocity set to `speed`."""
    y = np.array(y_rest, dtype=float)
    model.finalize()
    for mbs in model.multibody_systems():
        for b in range(mbs.n_bodies):
            y[mbs.u_index(b)] = speed
    return y


def static_contact_force(cfg: Any, preload: float, x0: float | None = None,
                         guess: np.ndarray | None = None, track: Any = _RUN_TRACK,
                         **kw: Any) -> tuple[float, np.ndarray]:
    """Contact force (N) at the static equilibrium of pantograph + busbar (+ car, at rest)
    for a spring preload, with the strip at `x0` (default load.x0), and that state. Newton
    starts from `guess` (an equilibrium of the same model for a nearby preload) if given,
    else from the assembly configuration. `track`: the car's irregularity profiles (default:
    the run's, for the config's own load.x0; pass them when moving x0, so that the car stands
    on the run's track and not on one generated for another start)."""
    if track is _RUN_TRACK and _values(cfg)["load"]["kind"] == "vehicle":
        track = vehicle_track(_values(cfg))
    if x0 is not None:
        cfg = _config_at(cfg, x0)
    model = build_model(cfg, preload=preload, at_rest=True, track=track, **kw)
    return _static_force(model, cfg, preload, guess)


def _config_at(cfg: Any, x0: float) -> Any:
    """`cfg` with load.x0 = x0."""
    v = {k: dict(sec) for k, sec in _values(cfg).items()}
    v["load"]["x0"] = float(x0)
    from .config.core import Config  # keeps the source: pantograph.model_file is relative to it
    return Config(v, getattr(cfg, "source", "<dict>"))


def _static_force(model: _core.Model, cfg: Any, preload: float,
                  guess: np.ndarray | None) -> tuple[float, np.ndarray]:
    """static_contact_force on a built model (whose spring preload is `preload`)."""
    model.finalize()
    integ = _core.Integrator(model, solver_options(cfg))
    try:
        start = model.initial_guess() if guess is None else guess
        y, _ = integ.solve_static(model, 0.0, start)
    except RuntimeError as exc:
        raise RuntimeError(f"pantograph static equilibrium (spring preload {preload:.6g} N): "
                           f"{exc}") from None
    out = model.evaluate_outputs(0.0, y, np.zeros(model.size))
    return float(out[list(model.output_names).index("contact_force")]), np.array(y)


def _spring_of(model: _core.Model, preload: float) -> tuple[Any, int] | None:
    """(system, force index) of the built-in pantograph's lift spring, built with `preload`,
    whose preload can be changed in place; None for a pantograph of the user's own (its
    preload may act anywhere: it is rebuilt for every preload)."""
    model.finalize()
    for mbs in model.multibody_systems():
        k = mbs.force_index("pantograph_spring")
        if k >= 0 and mbs.force_preload(k) == preload:
            return mbs, k
    return None


def calibration_positions(cfg: Any) -> list[float]:
    """Strip positions of the preload calibration: load.x0 and three more a quarter span
    apart (one busbar span in all, where the busbar has room), whose mean static force is
    the target."""
    v = _values(cfg)
    x0, span = v["load"]["x0"], v["busbar"]["span_length"]
    length = v["busbar"]["n_spans"] * span
    xs = [x0 + k * span / 4 for k in range(4)]
    return [x for x in xs if x < length - 1e-9] or [x0]


def calibrate_preload(cfg: Any, tol: float = 1e-4, max_iter: int = 20, reuse: bool = True,
                      **kw: Any) -> dict[str, Any]:
    """Pantograph-spring preload whose static contact force, averaged over one busbar span
    (static equilibria at `calibration_positions`), is pantograph.static_contact_force: the
    mean contact force of a crossing then equals the target (the force at a single position
    depends on where in the span it is, by the busbar's deflection times the pantograph's
    stiffness). Secant iteration on full static solves, from a first step that takes the
    force as proportional to the preload (the force is nearly affine in the preload, about
    1.5 N at zero preload, so the second step lands within tol: three evaluations). Returns
    the preload, the span-mean force, the force and the static state at load.x0 (the start
    of a run), and the number of solves.
    ``reuse``: build each position's model once and set its lift spring's preload (False:
    build it for every preload; the same numbers). Raises RuntimeError if it does not
    converge."""
    v = _values(cfg)
    target = v["pantograph"]["static_contact_force"]
    xs = calibration_positions(cfg)
    track = vehicle_track(v) if v["load"]["kind"] == "vehicle" else None
    solves = 0
    guesses: dict[int, np.ndarray] = {}  # the last equilibrium at each position
    models: dict[int, tuple] = {}        # position -> (its model, its config, its lift spring)

    def force_at(k: int, x: float, p: float) -> tuple[float, np.ndarray]:
        # static_contact_force(cfg, p, x0=x, ...), with the model of a position built once
        # where its spring's preload can be set: the preload is all that differs between
        # the preloads' models (the same numbers as building it again: test_pantograph.py)
        if k in models and models[k][2] is not None:
            model, c, (mbs, i) = models[k]
            mbs.set_force_preload(i, p)
        else:
            c = _config_at(cfg, x)
            model = build_model(c, preload=p, at_rest=True, track=track, **kw)
            models[k] = (model, c, _spring_of(model, p) if reuse else None)
        return _static_force(model, c, p, guesses.get(k))

    def mean_force(p):
        nonlocal solves
        forces, state = [], None
        for k, x in enumerate(xs):
            # warm start: the equilibrium for the previous preload is a few Newton steps away
            f, y = force_at(k, x, p)
            guesses[k] = y
            solves += 1
            forces.append(f)
            if k == 0:
                state = y
        return float(np.mean(forces)), forces[0], state

    p0 = v["pantograph"]["spring_preload"]
    if p0 == 0.0:  # a scale for the first secant step: the strip force times a lever ratio
        p0 = 5.0 * target
    f0, fx0, y0 = mean_force(p0)
    if abs(f0 - target) < tol:
        return {"preload": p0, "contact_force": f0, "contact_force_x0": fx0,
                "positions": xs, "solves": solves, "state": y0, "track": track}
    # first step as if the force were proportional to the preload (nearly so: the busbar and
    # the head spring carry it; 1.5 N of 58 N is not), so that the secant's second step is
    # short and its curvature error far below tol: three force evaluations, not four
    p1 = p0 * target / f0 if 0.0 < f0 < np.inf and p0 > 0.0 else p0 * 1.2 + 10.0
    f1, fx0, y1 = mean_force(p1)
    for _ in range(max_iter):
        if abs(f1 - target) < tol:
            return {"preload": p1, "contact_force": f1, "contact_force_x0": fx0,
                    "positions": xs, "solves": solves, "state": y1, "track": track}
        if f1 == f0:
            break
        p0, f0, p1 = p1, f1, p1 + (target - f1) * (p1 - p0) / (f1 - f0)
        f1, fx0, y1 = mean_force(p1)
    raise RuntimeError(f"pantograph.spring_preload: calibration to {target} N did not converge "
                       f"(last preload {p1:.6g} N gave {f1:.6g} N)")


def _output_info(cfg: Any) -> tuple[list[str], dict[str, str], dict[str, str]]:
    """Output names, units and descriptions of the model of `cfg` (its signals even when a
    run fails before its first output; none if the model itself cannot be built)."""
    try:
        model = build_model(cfg)
        model.finalize()
    except (RuntimeError, ValueError):
        return [], {}, {}
    names = list(model.output_names)
    return (names, dict(zip(names, model.output_units)),
            dict(zip(names, model.output_descriptions)))


def _static_failure_hint(message: str) -> str:
    """What to check, from the unknown the static solve's largest residual is at."""
    if "body 'car_body'" in message or "_bogie'" in message:
        return ("the car does not find its rest on the beam: check its supports and tires "
                "(vehicle.*) and the track input (track.*, track_beam.*)")
    if message.startswith("busbar") or " at busbar " in message:
        return "check the busbar's supports and end conditions (busbar.*)"
    return ("check the pantograph geometry (pantograph.knee, head_pivot, rod_base: a linkage "
            "at a dead point has no equilibrium) and pantograph.static_contact_force")


def simulate(cfg: Any, progress: Callable[[float, float], Any] | None = None,
             options: _core.SolverOptions | None = None) -> SimulationResult:
    """Run one simulation of a validated config. Failures come back as status 'failed' with
    the time and reason in `message` and everything computed up to then in the arrays."""
    t0 = _time.perf_counter()
    v = _values(cfg)
    calib = None
    opts = options if options is not None else solver_options(cfg)
    if v["load"]["kind"] in ("pantograph", "vehicle"):
        try:
            calib = calibrate_preload(cfg)
        except RuntimeError as exc:  # no static equilibrium: a failed run with the reason
            hint = _static_failure_hint(str(exc))
            names, units, desc = _output_info(cfg)
            return SimulationResult(time=np.zeros(0), signals={n: np.zeros(0) for n in names},
                                    units=units, descriptions=desc, stats={}, status="failed",
                                    message=f"at t = 0 s: {exc}; {hint}",
                                    wall_time=_time.perf_counter() - t0)
        model = build_model(cfg, preload=calib["preload"], track=calib["track"])
        if v["load"]["kind"] == "vehicle":
            # start from the static equilibrium at rest, every body then moving at the speed
            # (steady forward motion): the driven joints make x' = v, which a static solve
            # with y' = 0 cannot satisfy
            start = moving_start_state(model, calib["state"], v["load"]["speed"])
            opts.initial_state = list(start)
            opts.static_equilibrium = False
    else:
        model = build_model(cfg)
    model.finalize()
    res = _core.Integrator(model, opts).run(progress)
    out = res.outputs
    names = res.output_names
    signals = {n: np.array(out[:, i]) for i, n in enumerate(names)}
    units = dict(zip(names, res.output_units))
    desc = dict(zip(names, res.output_descriptions))
    states = res.states if opts.store_states else None
    stats = dict(res.stats)
    if calib is not None:
        stats["pantograph_spring_preload"] = calib["preload"]
        stats["static_contact_force"] = calib["contact_force"]  # span mean
        stats["static_contact_force_x0"] = calib["contact_force_x0"]
        stats["calibration_solves"] = calib["solves"]
    return SimulationResult(time=np.array(res.t), signals=signals, units=units,
                            descriptions=desc, stats=stats, status=res.status,
                            message=res.message, wall_time=_time.perf_counter() - t0,
                            events=list(res.events), states=states)
