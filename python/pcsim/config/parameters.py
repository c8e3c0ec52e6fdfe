"""The pcsim configuration parameters, declared once.

Each section is one ``Section(...)`` block below, followed by its consistency
checks.  To add a section, write one more block and add it to ``SCHEMA``;
validation, TOML output and ``docs/config.md`` follow automatically (then
regenerate the docs with ``python -m pcsim.config docs/config.md``).

Units are SI.  The ``doc`` of each parameter states the basis of its default
("assumed: ..." where it is an engineering guess rather than line data).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

from .schema import REQUIRED, Param, Schema, Section, Values

__all__ = ["SCHEMA", "busbar_length", "end_time"]

Errors = Iterator[tuple[str, str]]


def busbar_length(v: Values) -> float:
    """Busbar length in m: supports sit at x = i * span_length, i = 0..n_spans."""
    return v["busbar.n_spans"] * v["busbar.span_length"]


def end_time(v: Values) -> float:
    """Simulated end time in s, resolving ``t_end = 0`` to the busbar exit time."""
    t_end = v["simulation.t_end"]
    if t_end > 0:
        return t_end
    return (busbar_length(v) - v["load.x0"]) / v["load.speed"]


# ---------------------------------------------------------------------------
# [simulation]

def _check_end_time(v: Values) -> Errors:
    """With `simulation.t_end = 0` the load must start before the busbar end
    (`load.x0` < busbar length), so that the derived end time is > 0; a multibody
    pantograph must not run past the busbar end."""
    if v["simulation.t_end"] == 0:
        length, x0 = busbar_length(v), v["load.x0"]
        if x0 >= length:
            yield ("simulation.t_end",
                   f"0 means 'until the load leaves the busbar', but load.x0 = {x0:g} m "
                   f"is not before the busbar end at {length:g} m; give t_end > 0")
    elif v["load.kind"] in ("pantograph", "vehicle"):
        length, x0, speed = busbar_length(v), v["load.x0"], v["load.speed"]
        t_exit = (length - x0) / speed
        if v["simulation.t_end"] > t_exit * (1 + 1e-12):
            yield ("simulation.t_end",
                   f"the strip leaves the busbar at t = {t_exit:.6g} s (load.x0 + speed t = "
                   f"{length:g} m); the multibody pantograph has no end stop and its linkage "
                   f"cannot run without the busbar: give t_end <= {t_exit:.6g} s, or 0 (until "
                   f"the strip leaves)")


def _check_output_interval(v: Values) -> Errors:
    """`simulation.output_interval` must not exceed the simulated time."""
    t_end, dt = end_time(v), v["simulation.output_interval"]
    if 0 < t_end < dt:
        what = "simulation.t_end" if v["simulation.t_end"] > 0 else "the derived end time"
        yield ("simulation.output_interval",
               f"must be <= {what} ({t_end:g} s), got {dt!r}")


SIMULATION = Section(
    "simulation",
    "Time span and output sampling of a run.",
    (
        Param("t_end", float, "s", default=0.0, ge=0.0, doc=(
            "End time of the simulation (the run starts at t = 0). "
            "0 means 'until the load leaves the busbar': "
            "t_end = (busbar length - load.x0) / load.speed.")),
        Param("output_interval", float, "s", default=1e-3, gt=0.0, doc=(
            "Time between stored output samples. "
            "Default 1 ms (1 kHz): assumed ample for the contact-force band up to "
            "20 Hz evaluated in EN 50317/EN 50318 practice.")),
    ),
    checks=(_check_end_time, _check_output_interval),
)


# ---------------------------------------------------------------------------
# [solver]

MIN_STEP = 1e-12  # s


def _check_atol(v: Values) -> Errors:
    """`solver.atol` is 0 (automatic) or at least 1e-30."""
    a = v["solver.atol"]
    if 0 < a < 1e-30:
        yield ("solver.atol", f"must be 0 (automatic) or >= 1e-30, got {a!r}")


def _check_steps(v: Values) -> Errors:
    """`solver.initial_step` must not exceed `solver.max_step` when both are set (> 0), and
    each is 0 or at least 1e-12 s: smaller steps no longer advance the time of a run
    (t + h == t in double precision beyond t = 1e-12 / 2.2e-16 = 4500 s, and IDA's own
    checks underflow)."""
    h0, hmax = v["solver.initial_step"], v["solver.max_step"]
    for name, h in (("initial_step", h0), ("max_step", hmax)):
        if 0 < h < MIN_STEP:
            yield (f"solver.{name}", f"must be 0 or >= {MIN_STEP:g} s, got {h!r}")
    if h0 > 0 and hmax > 0 and h0 > hmax:
        yield ("solver.initial_step", f"must be <= solver.max_step ({hmax:g} s), got {h0!r}")


SOLVER = Section(
    "solver",
    "Settings of the SUNDIALS IDA integrator (variable-order BDF).",
    (
        Param("rtol", float, "-", default=1e-6, gt=0.0, lt=1.0, doc=(
            "Relative tolerance of IDA's local error test. "
            "Default: assumed tight enough for contact-force statistics.")),
        Param("atol", float, "-", default=0.0, ge=0.0, doc=(
            "Absolute tolerance of IDA's local error test, applied to every state "
            "component in its own SI unit (m, rad, m/s, ...). 0 = automatic: 1e-8 for the "
            "busbar with a moving force or the oscillator (assumed small against busbar "
            "deflections of the order of mm); 1e-9 for the multibody models (load.kind = "
            "'pantograph' or 'vehicle'), whose BDF2 steps are set by the small components "
            "(busbar deflection, penetration, modal coordinates): measured on the car at "
            "40 km/h against tight references with solver.error_norm = 'rms', the "
            "contact-force SD is 1.3-3 % low with 1e-8, 0.2-0.7 % with 1e-9 (1.5x the cost "
            "of 1e-8), 0.05-0.2 % with 1e-10 (2.2x); with the block norm (the default) "
            "1.4 % with 1e-8 and 0.32 % with 1e-9 on the test's case "
            "(tests/python/test_coupled_accuracy.py). "
            "Otherwise at least 1e-30: far below the double-precision resolution of any "
            "deflection, while smaller values make IDA's error weights 1 / atol overflow.")),
        Param("rotation_tolerance", str, "-", default="norm", choices=("norm", "component"),
              doc=(
            "How IDA's error test weighs the bodies' Euler parameters and angular "
            "velocities. 'norm' (default): against the unit quaternion's norm, every "
            "parameter within rtol + atol and every angular velocity within (rtol + atol) "
            "2 pi 100 Hz (as for every velocity-level unknown), for every axis and body frame "
            "alike. 'component': like the other unknowns, rtol |e_i| + atol, pcsim's earlier "
            "rule, under which a body's small rotations about an axis whose e_i stays near 0 "
            "are held up to 1 / rtol times tighter than the same rotations in a body frame "
            "turned about that axis (tests/python/test_rotation_tolerance.py). Measured on "
            "the car (README, Performance): 1.7-1.9x fewer IDA steps, contact-force "
            "statistics within 0.09 % of converged references.")),
        Param("busbar_rotation_tolerance", str, "-", default="deflection",
              choices=("deflection", "unit"), doc=(
            "How IDA's error test weighs the FE busbar's nodal rotations and their rates. "
            "'deflection' (default): atol divided by 4/27 of the node's longer adjacent "
            "element, the most a nodal rotation error of 1 rad moves the Hermite deflection "
            "between two nodes, in m: each rotation held to the deflection error it makes "
            "(13.5x atol in rad on 0.5 m elements, 27x on 0.25 m). 'unit': atol in rad (and "
            "atol 2 pi f in rad/s, solver.velocity_tolerance_hz), like every other unknown "
            "in its own unit, pcsim's "
            "rule before 2026-12-25. Measured (README, Performance): on the study's car "
            "4-12 % fewer steps and most error-test failures at the element boundaries at "
            "80 km/h gone, the four-speed study's statistics within 0.05 % of those with "
            "'unit', the worst contact-force error against converged references 0.27 % "
            "(0.23 % with 'unit'), the car's 1 km FE window in 0.76x the core time; on the "
            "oscillator 2-4x more accurate, up to 1.1x the core time on 100 m and "
            "0.8-0.9x on 1 and 10 km and in the window. "
            "The modal form has no nodal rotations.")),
        Param("velocity_tolerance_hz", float, "Hz", default=100.0, gt=0.0, le=1e6, doc=(
            "Velocity-level unknowns (the bodies' velocities and angular velocities, the "
            "busbar's deflection and rotation rates, the oscillator's) get the absolute "
            "tolerance atol x 2 pi f: their errors weigh like the position errors of an "
            "oscillation at f. For content below f the position test binds (a velocity error "
            "at angular frequency w moves the position by 1 / w of it); above f the velocity "
            "test holds the positions tighter than atol, by f / (its frequency). Any f above "
            "the 0-50 Hz band of the evaluation and the spectra leaves the band to the "
            "position test; f then sets how tightly content far above it is followed (the "
            "strip on the contact stiffness, stiff joints). Default 100 Hz: assumed, above "
            "the band, pcsim's rule. A flexible body's modal rates have their own key, "
            "solver.modal_velocity_tolerance_hz. Measured (README, Performance, 'The "
            "velocities' tolerance'), 1000 Hz on the study's car: 18-45 % fewer steps at "
            "80 km/h, statistics within 0.1 % of converged references; not the default: the "
            "self-comparisons of the car's window and of the beam's rigid motion then differ "
            "5-14x more than with 100 Hz. On the oscillator no gain.")),
        Param("modal_velocity_tolerance_hz", float, "Hz", default=100.0, gt=0.0, le=1e6, doc=(
            "The same for a flexible body's modal rates: atol x 2 pi f. A mode's content lies "
            "at its own frequency, above the band, where this test, not the position test, "
            "holds its deflection. Default 100 Hz (the rule so far): with 1000 Hz the "
            "flexible pendulum's deflection against the elastica went from 0.57 % to 2.1 % "
            "of its largest value (tests/python/test_multibody_api.py).")),
        Param("atol_multiplier", float, "-", default=0.0, ge=0.0, doc=(
            "Absolute tolerance of the constraint multipliers and contact forces in Newton's "
            "convergence test (they are out of IDA's error test). 0 = automatic: 1e-6 for the "
            "busbar with a moving force or the oscillator; 1e-3 for the multibody models, "
            "whose index-2 iteration matrices have condition numbers of 1e17-1e20: with 1e-6 a "
            "stiffened rigid-flexible pantograph failed Newton at t = 0 (measured). With 1e-4 "
            "(the earlier value) the reactions, not the unknowns of the error test, made "
            "Newton take a second iteration in a third of the car's steps; with 1e-3 1.01 "
            "iterations per step, the same steps and contact-force errors (car on 1 km: "
            "3 686 -> 2 679 iterations for 2 652 steps, worst error 0.037 % both; "
            "README, Performance).")),
        Param("error_norm", str, "-", default="block", choices=("block", "max", "rms"), doc=(
            "Norm of IDA's error and Newton tests over the weighted errors "
            "e_i / (rtol |y_i| + atol_i). 'rms': IDA's own root mean square over all "
            "unknowns; on a long busbar, nearly all of them at rest far from the contact, the "
            "error it allows near the contact grows like the square root of the length. "
            "'max': the largest, every unknown within its own tolerance. 'block' (default): "
            "the largest RMS over blocks of at most 64 unknowns of one kind and component "
            "(32 busbar nodes): independent of the length like 'max', each unknown within 8x "
            "its tolerance, and far fewer error-test failures than 'max' where the contact "
            "crosses element boundaries. Measured (benchmarks/bench_accuracy.py, "
            "benchmarks/README.md).")),
        Param("klu_ordering", str, "-", default="auto", choices=("auto", "amd", "colamd"),
              doc=(
            "Fill-reducing ordering of KLU's factorization of IDA's iteration matrix. 'auto' "
            "(default): the run's first factorization is made with AMD and with COLAMD and the "
            "one with fewer nonzeros in L + U is kept (every linear solve costs about that "
            "many operations); measured: the car's 1 221 unknowns 30 619 (AMD) -> 26 057 "
            "(COLAMD), 4 % of the rigid-flexible case's wall time; the busbar's banded "
            "matrix keeps AMD (the results bit for bit those of AMD). The solver statistics "
            "name the ordering used (klu_ordering).")),
        Param("kinematic_elimination", str, "-", default="auto", choices=("auto", "on", "off"),
              doc=(
            "The kinematic rows y_i' - y_j = 0 (the busbar's and the oscillator's positions "
            "against their velocities) eliminated from Newton's linear systems before KLU, "
            "which then factors and solves the rest: for the busbar the effective-stiffness "
            "form cj M + C + K / cj on the velocities, half the unknowns and under half the "
            "factors' nonzeros. The same solutions to round-off "
            "(tests/cpp/test_integrator.cpp). 'auto' (default): the run's first reducible "
            "matrix is factored both ways and the cheaper solve kept (the factors' nonzeros, "
            "the elimination's own work weighed at half); measured per solve, whole against "
            "reduced: car on 1 km 162 against 139 us, the oscillator's busbar window 22.1 "
            "against 19.1 us; on a 40 m car the whole system's COLAMD ordering is the "
            "sparser (19 763 against 22 438 nonzeros) and is kept. 'on': always; 'off': "
            "never. The solver statistics count the rows (eliminated_rows).")),
        Param("max_step", float, "s", default=0.0, ge=0.0, doc=(
            "Largest internal step; 0 = unlimited (IDA's default).")),
        Param("initial_step", float, "s", default=0.0, ge=0.0, doc=(
            "First internal step; 0 = automatic: IDA's own estimate, except for the "
            "multibody models (load.kind = 'pantograph' or 'vehicle'), which start with "
            "1e-5 s: IDA's estimate from the y' norms can be 1e-13 s there, where Newton on "
            "the index-2 constraints is ill-conditioned and the start fails (measured).")),
        Param("step_hold", float, "-", default=0.0, ge=0.0, le=1.0, doc=(
            "IDA keeps its step while the step-size ratio it would choose lies between "
            "step_hold and 2 (IDASetEtaFixedStepBounds); below it the step shrinks, a new cj "
            "and so a new linear setup. 0 = automatic: 0.7 for the multibody models, whose "
            "setups are costly (the multibody partials, a KLU refactorization); IDA's own 1 "
            "otherwise (any ratio below 1 shrinks the step by at least 10 %). Measured on "
            "the car on 1 km: 150 setups for 3 089 steps with 1, 16 for 2 652 with 0.7, "
            "worst contact-force error 0.022 and 0.037 % (README, Performance).")),
        Param("max_steps", int, "-", default=50000, ge=1, doc=(
            "Maximum number of internal steps between two output times (IDA mxstep) "
            "before the run fails. Default: assumed generous; IDA's own default is 500.")),
        Param("max_order", int, "-", default=0, ge=0, le=5, doc=(
            "Maximum BDF order (IDA maxord). 0 = automatic: 5 (IDA's maximum and default) "
            "for the busbar with a moving force or the oscillator; 2 for the multibody "
            "models (load.kind = 'pantograph' or 'vehicle'): BDF2 is A-stable and steps over "
            "the lightly damped kHz modes of the flexible links and the stiff joints, where "
            "orders 3-5 (not A-stable) fail Newton and error tests every few steps; measured "
            "on the car with the rigid-flexible pantograph at 40 km/h: 10x fewer wall seconds; "
            "with the automatic atol (1e-9) the contact-force SD is within 1 % (0.65 % "
            "measured) of an order-5 run at rtol 1e-8 "
            "(tests/python/test_coupled_accuracy.py).")),
        Param("step_report", bool, "-", default=False, doc=(
            "Report what sets the step. After every step, the unknown with the largest "
            "weighted local error estimate of those in the error test is counted against its "
            "group (e.g. the busbar's rotation rates, a body's Euler parameter e1, a mode), "
            "and the step against its BDF order: the solver statistics gain step_groups "
            "(group: steps, most first) and order_steps (steps at each order, index = "
            "order). It only reads IDA's estimates: the run is the same bit for bit. Off by "
            "default (one more pass over the unknowns per step).")),
    ),
    checks=(_check_steps, _check_atol),
)


# ---------------------------------------------------------------------------
# [busbar]

def _check_probes(v: Values) -> Errors:
    """Every `busbar.probes` position must lie on the busbar, 0 <= x <= n_spans * span_length."""
    length = busbar_length(v)
    for i, x in enumerate(v["busbar.probes"]):
        if not 0.0 <= x <= length:
            yield (f"busbar.probes[{i}]",
                   f"must be within the busbar [0, {length:g}] m, got {x!r}")


# The window under the car: the smallest settings measured to match the whole line
# (README, Performance; tests/python/test_busbar_window.py): spans behind and ahead of the
# load, absorbing-layer spans, and the layers' largest damping (1/s).
CAR_WINDOW = {"lag": 24, "ahead": 35, "sponge": 10, "damping": 100.0, "static_end": 6}


def _check_window(v: Values) -> Errors:
    """A moving window needs room: lag + shift spans < window spans <= n_spans, and a load
    that moves (load.kind with a speed); under the car, at least the verified CAR_WINDOW."""
    w = v["busbar.window_spans"]
    if w == 0:
        return
    lag, step = v["busbar.window_lag_spans"], v["busbar.window_shift_spans"]
    if v["load.kind"] == "vehicle" and w < v["busbar.n_spans"]:
        # the car's contact force depends on the busbar far behind and ahead of it (3-9 Hz
        # waves): verified only from these settings up (README, Performance); the oscillator's
        # defaults (lag 6, 3-span layers at 200 1/s) leave the whole line's SD by 1.1 %
        damping = v["busbar.window_sponge_damping"]
        short = [  # (key, verified, what it needs, got)
            ("busbar.window_lag_spans", lag >= CAR_WINDOW["lag"],
             f">= {CAR_WINDOW['lag']} spans behind the load", lag),
            ("busbar.window_spans", w - lag - step >= CAR_WINDOW["ahead"],
             f">= {CAR_WINDOW['ahead']} spans ahead of the load: window_spans >= "
             f"window_lag_spans + window_shift_spans + {CAR_WINDOW['ahead']} = "
             f"{lag + step + CAR_WINDOW['ahead']}", w),
            ("busbar.window_sponge_spans",
             v["busbar.window_sponge_spans"] >= CAR_WINDOW["sponge"],
             f"absorbing layers of >= {CAR_WINDOW['sponge']} spans",
             v["busbar.window_sponge_spans"]),
            ("busbar.window_sponge_damping", 0 < damping <= CAR_WINDOW["damping"],
             f"layer damping in (0, {CAR_WINDOW['damping']:g}] 1/s", f"{damping:g}"),
            ("busbar.window_static_end_spans",
             v["busbar.window_static_end_spans"] >= CAR_WINDOW["static_end"],
             f">= {CAR_WINDOW['static_end']} spans of static ends",
             v["busbar.window_static_end_spans"]),
        ]
        for key, ok, need, got in short:
            if not ok:
                yield (key, f"under the car (load.kind = 'vehicle') the window is verified "
                            f"with {need}, got {got}")
    if v["busbar.window_static_end_spans"] > 0 and w < v["busbar.n_spans"]:
        if v["busbar.rigid_supports"]:
            yield ("busbar.window_static_end_spans",
                   "the static window ends are built on spring supports only, not with "
                   "busbar.rigid_supports; set 0")
    if w > v["busbar.n_spans"]:
        yield ("busbar.window_spans",
               f"must be <= busbar.n_spans ({v['busbar.n_spans']}), got {w}")
    if lag + step >= w:
        yield ("busbar.window_spans",
               f"must exceed window_lag_spans + window_shift_spans ({lag + step}), got {w}")
    sponge = v["busbar.window_sponge_spans"] if v["busbar.window_sponge_damping"] > 0 else 0
    if sponge and lag < sponge:
        yield ("busbar.window_lag_spans",
               f"must be >= window_sponge_spans ({sponge}): the load stays out of the "
               f"absorbing layer behind it, got {lag}")
    if sponge and w - lag - step < sponge:
        yield ("busbar.window_spans",
               f"must be >= window_lag_spans + window_shift_spans + window_sponge_spans "
               f"({lag + step + sponge}): the load stays out of the absorbing layer ahead, "
               f"got {w}")


def _check_modal(v: Values) -> Errors:
    """The modal form (busbar.modal_cutoff_hz > 0), whole or in a window, is on rigid
    track-beam brackets, under an undamped penalty contact."""
    if v["busbar.modal_cutoff_hz"] == 0:
        return
    if v["contact.damping"] > 0:
        yield ("busbar.modal_cutoff_hz", "the modal form's static correction needs "
                                         "contact.damping = 0")
    if v["track_beam.model"] == "flexible":
        yield ("busbar.modal_cutoff_hz", "a busbar on flexible girders (track_beam.model = "
                                         "'flexible') must be the FE form; set 0")


def _check_mesh(v: Values) -> Errors:
    """The busbar length `n_spans * span_length` must be a finite number, the element length
    `span_length / elements_per_span` large enough for distinct node positions in double
    precision, and a busbar of a single element cannot be clamped at both ends (no degree
    of freedom would be left)."""
    length = busbar_length(v)
    if not math.isfinite(length):
        yield ("busbar.span_length",
               f"n_spans * span_length overflows ({v['busbar.n_spans']} x "
               f"{v['busbar.span_length']!r} m); give a finite busbar length")
        return
    h = v["busbar.span_length"] / v["busbar.elements_per_span"]
    if not h > 4 * math.ulp(length):
        yield ("busbar.elements_per_span" if v["busbar.elements_per_span"] > 1
               else "busbar.span_length",
               f"elements of span_length / elements_per_span = {h!r} m cannot be told apart "
               f"on a busbar {length!r} m long in double precision")
    w = v["busbar.window_spans"]
    spans = w if 0 < w < v["busbar.n_spans"] else v["busbar.n_spans"]
    if (spans * v["busbar.elements_per_span"] == 1
            and v["busbar.left_end"] == v["busbar.right_end"] == "clamped"):
        yield ("busbar.elements_per_span",
               "a single element clamped at both ends has no free degree of freedom; "
               "use elements_per_span >= 2 (or another left_end / right_end)")


_END_DOC = (
    "Boundary condition at the {side} end of the busbar (x = {x}), in addition to "
    "the support located there: 'free' (held only by that support), 'pinned' "
    "(deflection fixed to zero), 'clamped' (deflection and slope fixed). "
    "Default 'free': assumed, the profile simply ends at its last support.")

BUSBAR = Section(
    "busbar",
    "The rigid catenary: an aluminium conductor profile holding the contact wire, "
    "modelled as an Euler-Bernoulli beam on discrete supports. Supports sit at "
    "x = i * span_length for i = 0 .. n_spans, so the busbar is "
    "n_spans * span_length long; x is measured from its left end. "
    "Deflection y is positive in the direction the pantograph pushes.",
    (
        Param("n_spans", int, "-", default=10, ge=1, doc=(
            "Number of spans (support intervals). Default: assumed, a 100 m test "
            "section, long enough for the response to settle after the entry.")),
        Param("span_length", float, "m", default=10.0, gt=0.0, doc=(
            "Distance between neighbouring supports. Default: assumed, typical "
            "rigid catenary support spacing of 8 to 12 m.")),
        Param("elements_per_span", int, "-", default=20, ge=1, doc=(
            "Number of beam finite elements per span. Default: assumed, 0.5 m "
            "elements for 10 m spans; check convergence by doubling it.")),
        Param("EI", float, "N m^2", default=1.61e5, gt=0.0, doc=(
            "Bending stiffness of the profile with its contact wire. Default "
            "1.61e5 N m^2 = 70 GPa x 2.3e-6 m^4 (about 2200 mm^2 aluminium profile, "
            "second moment for lateral bending): assumed, order of magnitude of a "
            "standard rigid catenary profile, to be replaced by line data.")),
        Param("mass_per_length", float, "kg/m", default=7.2, gt=0.0, doc=(
            "Mass per unit length of profile and contact wire. Default per the "
            "model notes: 6.1 kg/m aluminium profile + 1.1 kg/m copper contact "
            "wire = 7.2 kg/m.")),
        Param("rayleigh_alpha", float, "1/s", default=0.0, ge=0.0, doc=(
            "Mass-proportional Rayleigh damping coefficient (C = alpha M + beta K). "
            "Default: assumed, none.")),
        Param("rayleigh_beta", float, "s", default=1e-4, ge=0.0, doc=(
            "Stiffness-proportional Rayleigh damping coefficient. Default: assumed, "
            "light damping (damping ratio beta * omega / 2 = 0.6 % at 20 Hz), to be "
            "replaced by measured damping.")),
        Param("left_end", str, "-", default="free", choices=("free", "pinned", "clamped"),
              doc=_END_DOC.format(side="left", x="0")),
        Param("right_end", str, "-", default="free", choices=("free", "pinned", "clamped"),
              doc=_END_DOC.format(side="right", x="n_spans * span_length")),
        Param("support_stiffness", float, "N/m", default=1e7, gt=0.0, doc=(
            "Vertical stiffness of each support. Default: assumed, order of magnitude "
            "of a bolted support bracket with insulator, to be replaced by line data.")),
        Param("support_damping", float, "N s/m", default=0.0, ge=0.0, doc=(
            "Vertical viscous damping of each support. Default: assumed, none.")),
        Param("support_mass", float, "kg", default=0.0, ge=0.0, doc=(
            "Mass lumped on the busbar at each support (clamp parts moving with the "
            "profile). Default: assumed, negligible.")),
        Param("support_rotational_stiffness", float, "N m/rad", default=0.0, ge=0.0, doc=(
            "Rotational stiffness of each support acting on the busbar slope. "
            "Default 0: assumed, the clamp lets the profile rotate freely.")),
        Param("rigid_supports", bool, "-", default=False, doc=(
            "If true, the supports are rigid pins (zero deflection) instead of "
            "springs; support_stiffness, support_damping and support_mass are then "
            "ignored.")),
        Param("probes", list, "m", default=[], doc=(
            "Positions x along the busbar where the deflection is written to the "
            "output (NaN while a moving window does not cover them). Default: none.")),
        Param("modal_cutoff_hz", float, "Hz", default=0.0, ge=0.0, doc=(
            "0 (default): the FE busbar, every nodal dof an unknown. > 0: its modal form "
            "(pcsim.busbar_modes): the FE model's modes below this frequency, with its "
            "damping in modal coordinates, plus the static correction at the contact (the residual "
            "flexibility of the modes left out, so the static deflection under the load is "
            "the FE model's at any cut-off). The modes above it then answer the contact "
            "quasi-statically instead of vibrating, and the integrator need not follow "
            "them. Not with contact damping or flexible girders. Measured against "
            "the FE form (tests/python/test_busbar_modes.py, oscillator on 3 spans): "
            "contact-force mean, SD, max, min within 0.067 / 0.0049 / 0.0010 % at 30 / 100 "
            "/ 200 Hz; speed and accuracy on the study's car: README, Performance. With a "
            "window (window_spans): the window's modes with its static ends, plus the "
            "static response to loads at its end nodes, kept quasi-static; within 0.0035 N "
            "of the FE window at 100 Hz (tests/python/test_busbar_modal_window.py); the "
            "oscillator's 1 km crossing 5-6x faster (README, Performance).")),
        Param("modal_jacobian", str, "-", default="sparse", choices=("sparse", "full"),
              doc=(
            "The modal form's dense couplings between modes (a window's absorbing layers and "
            "static-end changes, discrete support dampers) in Newton's iteration matrix. "
            "'sparse' (default): only their diagonal and the quasi-static modes' rows and "
            "columns; a damping coupling c between two dynamic modes sits beside cj ~ 1/h on "
            "the diagonal, a stiffness coupling k beside cj^2, so Newton's convergence slows "
            "by about |c| / cj + |k| / cj^2 per iteration while the dense block's LU fill "
            "goes; the residual keeps every term, so the solution is the same. 'full': every "
            "term (exact Newton). Measured (README, Performance): the car's 1 km crossing "
            "in a 60-span window below 50 Hz 1.9x faster (core 18.8 -> 9.9 s, the same "
            "104 000 steps within 1 %, statistics within 0.002 N), the oscillator's window "
            "below 100 Hz 2.6x (tests/python/test_busbar_modal_window.py). Newton slows "
            "where the couplings reach cj: layers of 2 000 1/s (10x the default) made 503 "
            "Newton failures in 16 466 steps against 1 in 10 792, though still faster; "
            "choose 'full' there.")),
        Param("window_spans", int, "-", default=0, ge=0, doc=(
            "Length, in spans, of a window of busbar that travels with the load; only "
            "the window is integrated, so the cost per second no longer grows with the "
            "busbar length. The busbar ahead enters the window at rest (on its brackets, "
            "given the node it joins), the busbar left behind is dropped, and the window's "
            "two ends carry left_end / right_end and the static ends "
            "(window_static_end_spans), with absorbing layers (window_sponge_*) inside them "
            "once they are away from the busbar's own ends. 0 (default): the whole busbar, "
            "no window. The window stands for a busbar without end reflections; its "
            "difference from the whole (finite, reverberant) busbar is measured in "
            "tests/python/test_busbar_window.py and benchmarks/bench_busbar.py and quoted "
            "in the README. Under the car (load.kind = 'vehicle') its contact force "
            "depends on the busbar far behind and ahead of the load (3-9 Hz waves), and "
            "only settings from the verified ones up are accepted: window_lag_spans >= 24, "
            "35 spans ahead of the load (so window_spans >= 60 with the default shift), "
            "window_sponge_spans >= 10 at window_sponge_damping <= 100 1/s, "
            "window_static_end_spans >= 6 (measured against the whole line: README, "
            "Performance).")),
        Param("window_lag_spans", int, "-", default=6, ge=0, doc=(
            "Spans of the window kept behind the load, absorbing layer included. "
            "Default: assumed, 6 spans (3 free spans behind the load plus the default "
            "3-span layer).")),
        Param("window_shift_spans", int, "-", default=1, ge=1, doc=(
            "Spans the window moves on at each shift. Default 1: the smallest step, "
            "keeping the load at the same place in the window.")),
        Param("window_sponge_spans", int, "-", default=3, ge=0, doc=(
            "Spans at each end of the window that form an absorbing layer (extra "
            "mass-proportional damping rising quadratically towards the window's end), so "
            "waves running away from the load leave the window instead of reflecting "
            "back; the layer behind the load acts once the window has left the busbar's "
            "start, the one ahead until the window reaches its end. Part of window_spans. "
            "Default: assumed, 3 spans (30 m at 10 m spans, longer than the bending waves "
            "of the first pass bands); measured: with the layers the 1 km crossing's "
            "contact-force SD changes by 2e-5 between 14- and 20-span windows, by 3e-3 "
            "without them, and the run is 2.6x faster (quieter restarts at the shifts).")),
        Param("window_sponge_damping", float, "1/s", default=200.0, ge=0.0, doc=(
            "Mass-proportional damping coefficient reached at the outer edge of each "
            "absorbing layer. 0: no layers. Default: assumed, 200 1/s (critical for "
            "waves of 16 Hz at the edge, a ramp gentle enough not to reflect the slower "
            "ones; 50 and 800 1/s changed the SD of a 400 m test by under 0.4 %).")),
        Param("window_static_end_spans", int, "-", default=6, ge=0, doc=(
            "Spans of busbar beyond each end of the window held at static rest on its "
            "brackets and condensed onto the window's end node (a static stiffness and "
            "load), so that the window rests where the whole line rests, and the busbar "
            "entering at a shift, put at that rest given the node it joins, leaves that "
            "node's forces as they were. Cut where the busbar ends. 0: the window's ends "
            "bare (left_end / right_end only); the entering busbar then pulls on the node "
            "it joins, and with the busbar hung on a rough track beam IDA fails after some "
            "shifts. Only on spring supports (not rigid_supports). Default: assumed, 6 "
            "spans: on supports this stiff (support_stiffness 1300x a span's 48 EI / L^3) "
            "a continuous beam passes about 2 - sqrt(3) = 0.27 of a support's moment on to "
            "the next, so 6 spans leave 4e-4 of the end effect.")),
    ),
    checks=(_check_mesh, _check_probes, _check_window, _check_modal),
)


# ---------------------------------------------------------------------------
# [load]

LOAD = Section(
    "load",
    "What moves along the busbar: a constant force or a pantograph (oscillator).",
    (
        Param("kind", str, "-", default="moving_force",
              choices=("moving_force", "oscillator", "pantograph", "vehicle"),
              doc=("'moving_force': a constant force `force` moving at `speed`; "
                   "'oscillator': the lumped-mass pantograph of [oscillator] in "
                   "penalty contact with the busbar (see [contact]); 'pantograph': the "
                   "multibody pantograph of [pantograph] (rigid or rigid-flexible) on a "
                   "fixed base, in penalty contact with the busbar; 'vehicle': that "
                   "pantograph on the front bogie of the car of [vehicle], running on the "
                   "track-beam irregularity of [track]. load.x0 is where the strip touches "
                   "the busbar at t = 0.")),
        Param("speed", float, "m/s", default=REQUIRED, gt=0.0,
              note="a speed of zero never crosses the busbar", doc=(
                  "Constant speed of the contact point along the busbar. Give exactly "
                  "one of load.speed (m/s) or load.speed_kmh (km/h); a value given as "
                  "speed_kmh is converted to speed = speed_kmh / 3.6 m/s and stored "
                  "as load.speed.")),
        Param("speed_kmh", float, "km/h", gt=0.0, alternative_for="speed", per_primary=3.6,
              note="a speed of zero never crosses the busbar", doc=(
                  "Alternative to load.speed in km/h; exactly one of the two must be "
                  "given. Converted to load.speed = speed_kmh / 3.6 m/s.")),
        Param("x0", float, "m", default=0.0, doc=(
            "Position of the contact point along the busbar at t = 0. "
            "Default: the left end.")),
        Param("force", float, "N", default=120.0, doc=(
            "Force of the moving_force load on the busbar, positive in +y (the "
            "direction in which a pantograph pushes). Used only with "
            "kind = 'moving_force'. Default: assumed, typical static contact force "
            "of a pantograph on rigid catenary (order of 100 to 150 N).")),
    ),
)


# ---------------------------------------------------------------------------
# [oscillator]

def _check_oscillator_lengths(v: Values) -> Errors:
    """`oscillator.stiffness`, `damping` and `static_force` need one entry per mass."""
    n = len(v["oscillator.masses"])
    for name in ("stiffness", "damping", "static_force"):
        key = f"oscillator.{name}"
        if key in v and len(v[key]) != n:
            yield (key, f"expected {n} values (one per mass, as oscillator.masses), "
                        f"got {len(v[key])}")


OSCILLATOR = Section(
    "oscillator",
    "Lumped-mass pantograph model: a chain of masses from a base fixed at y = 0 "
    "to the contact strip, moving with load.speed from load.x0.",
    (
        Param("masses", list, "kg", default=REQUIRED, gt=0.0, min_len=1, max_len=2, doc=(
            "Masses from the base upward (1 or 2 entries); the last one carries the "
            "contact strip and touches the busbar.")),
        Param("stiffness", list, "N/m", default=REQUIRED, ge=0.0, doc=(
            "Spring stiffnesses, one per mass: element 0 couples mass 0 to the base "
            "(fixed at y = 0), element i couples mass i-1 to mass i.")),
        Param("damping", list, "N s/m", default=REQUIRED, ge=0.0, doc=(
            "Viscous dampers, one per mass, in the same layout as stiffness.")),
        Param("static_force", list, "N", default=REQUIRED, doc=(
            "Constant force on each mass in +y, i.e. toward the busbar (static "
            "uplift), one per mass.")),
    ),
    active_when=("load.kind", "oscillator"),
    checks=(_check_oscillator_lengths,),
)


# ---------------------------------------------------------------------------
# [pantograph]

_T1 = ("The paper's Table 1 (pantograph parameters) is missing from our copy (model notes "
       "2.2); ")


def _pt(name, default, doc):
    return Param(name, list, "m", default=default, min_len=2, max_len=2, doc=doc)


def _tube(link, d, w, basis):
    return (
        Param(f"{link}_diameter", float, "m", default=d, gt=0.0, doc=(
            f"Outer diameter of the {link.replace('_', ' ')} tube. Default {d * 1e3:g} mm: "
            + basis)),
        Param(f"{link}_wall", float, "m", default=w, gt=0.0, doc=(
            f"Wall thickness of the {link.replace('_', ' ')} tube. Default {w * 1e3:g} mm: "
            + basis)),
    )


def _check_pantograph(v: Values) -> Errors:
    """The linkage must be a proper four-bar and parallelogram, tubes not solid beyond; every
    point within 1.5 m of the pivot A and every length at most 1.5 m (plausibility: a side
    collector reaches about 0.5 m)."""
    import numpy as np
    if v["pantograph.model"] == "file" and not v["pantograph.model_file"].strip():
        yield ("pantograph.model_file", "must name a Python file when model = 'file'")
    for link in ("lower_frame", "upper_frame", "support_rod", "steady_rod"):
        d, w = v[f"pantograph.{link}_diameter"], v[f"pantograph.{link}_wall"]
        if w > d / 2:
            yield (f"pantograph.{link}_wall", f"must be <= half the diameter ({d / 2:g} m), got {w:g}")
    B, C = np.array(v["pantograph.knee"]), np.array(v["pantograph.head_pivot"])
    D = np.array(v["pantograph.rod_base"])
    if np.linalg.norm(B) < 1e-3:
        yield ("pantograph.knee", "must differ from the pivot A at the origin")
    if np.linalg.norm(B - C) < 1e-3:
        yield ("pantograph.head_pivot", "must differ from the knee")
    if np.linalg.norm(D) < 1e-3:
        yield ("pantograph.rod_base", "must differ from the pivot A at the origin")
    # Plausibility: a side collector reaches about 0.5 m; points beyond MAX_PANTOGRAPH_REACH
    # are typing errors (knee = [10, 10] calibrated a 442 kN spring preload, "ok").
    for name in _PANTOGRAPH_POINTS:
        r = math.hypot(*v[f"pantograph.{name}"])  # no overflow warning for 1e300
        if r > MAX_PANTOGRAPH_REACH:
            yield (f"pantograph.{name}", f"is {r:.3g} m from the pivot A; a pantograph point "
                                         f"must lie within {MAX_PANTOGRAPH_REACH:g} m of it "
                                         "(a side collector reaches about 0.5 m)")
    for name in ("upper_extension", "head_drop", "strip_height", "strip_length"):
        if v[f"pantograph.{name}"] > MAX_PANTOGRAPH_REACH:
            yield (f"pantograph.{name}", f"must be <= {MAX_PANTOGRAPH_REACH:g} m (a side "
                                         f"collector's size), got {v[f'pantograph.{name}']:g}")


MAX_PANTOGRAPH_REACH = 1.5  # m: three times the reach of the assumed side collector
_PANTOGRAPH_POINTS = ("knee", "head_pivot", "rod_base", "spring_lever", "spring_anchor",
                      "damper_arm", "damper_base")


PANTOGRAPH = Section(
    "pantograph",
    "The monorail pantograph of the paper (section 2.1, Figs. 1 and 3) as a multibody system "
    "(pcsim.pantograph): base, lower frame, upper frame, support rod, steady rod, "
    "pantograph-head base, strip base, pantograph spring, damping cylinder, head spring. The "
    "linkage moves in the horizontal plane; points are given in the base frame at the working "
    "position (x along the track, y toward the busbar, lower-frame pivot A at the origin). "
    + _T1 + "every geometric, mass and section value below is an assumed value of a side "
    "collector of this size, to be replaced by the manufacturer's data.",
    (
        Param("model", str, "-", default="rigid", choices=("rigid", "rigid-flexible", "file"),
              doc=(
            "'rigid': all bodies rigid; 'rigid-flexible': support rod, lower frame, upper "
            "frame and steady rod flexible (floating frame of reference, modal coordinates), "
            "base, head base and strip base rigid, as in the paper; 'file': your own "
            "collector, built through pcsim.multibody by the Python file model_file.")),
        Param("model_file", str, "-", default="", pattern=r"(.*\.py)?",
              pattern_text="a path ending in .py, or empty", doc=(
            "With model = 'file': a Python file (absolute, or relative to the config file's "
            "directory) defining build(system, p, origin, strip, mount) that adds the "
            "collector to the pcsim.multibody.System `system` and returns the strip's contact "
            "marker. `p` is this section (its spring_preload is what the calibration to "
            "static_contact_force varies: use it as the lift spring's preload), `origin` the "
            "world point of the base (weld the base there to `mount`, a marker on the car, or "
            "to the ground when it is None), `strip` the world point where the strip must "
            "touch the busbar at t = 0 (origin + (S_x, S_y, 0) of the geometry keys above). "
            "The contact acts along world y (the busbar's lateral direction). Example: "
            "examples/user_pantograph.py.")),
        Param("static_contact_force", float, "N", default=58.68, gt=0.0, doc=(
            "Static contact force the pantograph spring preload is calibrated to: the mean "
            "of the static equilibria (pantograph + busbar, + car at rest) with the strip at "
            "load.x0 and three more points a quarter span apart, i.e. over one span, so "
            "that a crossing's mean contact force equals it (pcsim.model.calibrate_preload). "
            "Default 58.68 N: the paper's mean contact force (Tables 4-7).")),
        Param("spring_preload", float, "N", default=0.0, doc=(
            "Tension of the pantograph spring at the working position. Calibrated by "
            "pcsim (pcsim.model.calibrate_preload) so that the static contact force is "
            "static_contact_force; the value here is only the starting guess.")),
        _pt("knee", [0.36, 0.18], "Knee B (lower/upper frame hinge). Default: assumed, a "
            "0.40 m lower frame at 27 degrees, reach of a side collector about 0.5 m."),
        _pt("head_pivot", [0.02, 0.42], "Head-base pivot C at the upper frame's end. Default: "
            "assumed, a 0.42 m upper frame folding back over the base."),
        _pt("rod_base", [0.06, -0.04], "Support-rod pivot D on the base. Default: assumed, "
            "gives a four-bar A-B-E-D with a transmission angle of about 63 degrees at E."),
        Param("upper_extension", float, "m", default=0.06, gt=0.0, doc=(
            "Length of the upper frame beyond the knee, to the support-rod joint E. "
            "Default: assumed.")),
        Param("head_drop", float, "m", default=0.06, gt=0.0, doc=(
            "Offset (-y) of the steady-rod joints F (on the lower frame at the knee) and G "
            "(on the head base) from B and C: parallelogram B-C-G-F. Default: assumed.")),
        Param("strip_height", float, "m", default=0.08, gt=0.0, doc=(
            "Strip contact surface above the head pivot C (in y). Default: assumed.")),
        Param("strip_length", float, "m", default=0.4, gt=0.0, doc=(
            "Length of head base and strip along the track (their inertia). Default: "
            "assumed, typical collector shoe length.")),
        _pt("spring_lever", [-0.06, -0.03], "Pantograph spring's end on the lower frame (a "
            "lever behind A). Default: assumed."),
        _pt("spring_anchor", [-0.06, -0.25], "Pantograph spring's end on the base. Default: "
            "assumed; with the lever, a tension spring lifting the frame."),
        Param("spring_stiffness", float, "N/m", default=5000.0, ge=0.0, doc=(
            "Pantograph spring stiffness. Default: assumed, gives a soft characteristic "
            "(about 10^2 N/m at the strip), as collectors aim at a near-constant force.")),
        _pt("damper_arm", [0.12, 0.06], "Damping cylinder's end on the lower frame. Default: "
            "assumed."),
        _pt("damper_base", [0.14, -0.06], "Damping cylinder's end on the base. Default: "
            "assumed."),
        Param("damper_damping", float, "N s/m", default=150.0, ge=0.0, doc=(
            "Damping coefficient of the damping cylinder (positive-pole pantograph, paper "
            "2.1). Default: assumed.")),
        Param("head_spring_stiffness", float, "N/m", default=25000.0, ge=0.0, doc=(
            "Head suspension between head base and strip base (along y). Its preload is the "
            "static contact force, so that the strip sits at its working position under the "
            "static force. Default: calibrated (not in our copy of Table 1): puts the "
            "pantograph's head mode (rigid model on a 2-span default busbar, "
            "pcsim.analysis.linearized_modes) at 9.20 Hz, the speed-independent peak of the "
            "paper's head-acceleration spectra (Figs. 18-21: 9.05-9.47 Hz); checked in "
            "tests/python/test_pantograph.py. 8000 N/m gives 6.2 Hz, 15000 N/m 7.8 Hz.")),
        Param("head_spring_damping", float, "N s/m", default=20.0, ge=0.0, doc=(
            "Head suspension damping. Default: assumed.")),
        Param("head_mass", float, "kg", default=2.5, gt=0.0, doc=(
            "Pantograph-head base mass. Default: assumed.")),
        Param("strip_mass", float, "kg", default=1.8, gt=0.0, doc=(
            "Strip base with carbon strip. Default: assumed.")),
        Param("base_mass", float, "kg", default=8.0, gt=0.0, doc=(
            "Base (welded to the bogie frame or the ground). Default: assumed.")),
        Param("E", float, "Pa", default=210e9, gt=0.0, doc=(
            "Young's modulus of the frame tubes. Default: steel, EN 1993-1-1 3.2.6.")),
        Param("G", float, "Pa", default=81e9, gt=0.0, doc=(
            "Shear modulus of the frame tubes. Default: steel, EN 1993-1-1 3.2.6.")),
        Param("density", float, "kg/m^3", default=7850.0, gt=0.0, doc=(
            "Density of the frame tubes. Default: steel, EN 1991-1-1 Table A.4.")),
        *_tube("lower_frame", 0.05, 0.003, "assumed, the main arm carries the spring torque."),
        *_tube("upper_frame", 0.04, 0.0025, "assumed."),
        *_tube("support_rod", 0.02, 0.002, "assumed."),
        *_tube("steady_rod", 0.016, 0.002, "assumed."),
        Param("n_elements", int, "-", default=8, ge=1, doc=(
            "Beam elements per flexible link (rigid-flexible model). Default: assumed; the "
            "link frequencies change < 0.1 % from 8 to 16 elements (tests).")),
        Param("n_modes", int, "-", default=4, ge=0, le=6, doc=(
            "Modes kept per flexible link (Craig-Bampton, orthonormalised). Default: "
            "assumed, 4.")),
        Param("mode_kind", str, "-", default="craig-bampton", choices=("craig-bampton", "free"),
              doc=("Modal basis of the flexible links: Craig-Bampton with the joint nodes as "
                   "boundary (default) or free-free modes.")),
        Param("modal_damping", float, "-", default=0.02, ge=0.0, lt=1.0, doc=(
            "Modal damping ratio of every flexible mode. Default: assumed, 2 % (welded steel "
            "frames, 1-3 %).")),
    ),
    active_when=("load.kind", ("pantograph", "vehicle")),
    checks=(_check_pantograph,),
)


# ---------------------------------------------------------------------------
# [vehicle]

_T3 = "Table 3 of the paper"


def _f(name, unit, default, doc, **kw):
    return Param(name, float, unit, default=default, doc=doc, **kw)


def _check_vehicle(v: Values) -> Errors:
    """The car body keeps a positive mass: car_mass + payload > two bogies."""
    body = v["vehicle.car_mass"] + v["vehicle.payload"] - 2 * v["vehicle.bogie_mass"]
    if body <= 0:
        yield ("vehicle.car_mass", f"car mass + payload must exceed the two bogies "
                                   f"(2 x {v['vehicle.bogie_mass']:g} kg), got "
                                   f"{v['vehicle.car_mass']:g} + {v['vehicle.payload']:g} kg")


def _check_vehicle_geometry(v: Values) -> Errors:
    """Plausibility against the car and the beam: the busbar lies outside the beam face and
    within the car's width, the pantograph base (busbar_y minus the strip's reach) within
    the car's width, the pantograph on its bogie and its plane on the beam's side."""
    half_beam, half_car = v["vehicle.beam_width"] / 2, v["vehicle.car_width"] / 2
    y = v["vehicle.busbar_y"]
    if not -half_car <= y < -half_beam:
        yield ("vehicle.busbar_y", f"must lie outside the beam face (< -beam_width / 2 = "
                                   f"{-half_beam:g} m) and within the car's half width "
                                   f"({-half_car:g} m), got {y:g}")
    elif "pantograph.head_pivot" in v:
        base = y - (v["pantograph.head_pivot"][1] + v["pantograph.strip_height"])
        if not -half_car <= base <= half_car:
            yield ("vehicle.busbar_y", f"puts the pantograph base at y = {base:.3g} m "
                                       f"(busbar_y - head_pivot[1] - strip_height), outside "
                                       f"the car's width (+-{half_car:g} m)")
    x, reach = v["vehicle.pantograph_x"], v["vehicle.guide_axle_distance"]
    if abs(x) > reach:
        yield ("vehicle.pantograph_x", f"must be within the front bogie, |x| <= "
                                       f"guide_axle_distance ({reach:g} m), got {x:g}")
    z, z_low = v["vehicle.pantograph_z"], v["vehicle.stabilizing_z"] - 0.5
    if not z_low <= z <= 0.0:
        yield ("vehicle.pantograph_z", f"must lie on the beam's side, between 0.5 m below the "
                                       f"stabilizing wheels ({z_low:g} m) and the beam top "
                                       f"(0 m), got {z:g}")


VEHICLE = Section(
    "vehicle",
    "The straddle-monorail car (pcsim.vehicle): car body and two bogies (rigid, constant "
    "forward speed load.speed), per bogie 4 running, 4 guide and 2 stabilizing UA tires "
    "(parameters: pcsim.tire.PRESETS, each with its basis), two air springs, a lateral damper "
    "and a traction link. Heights z are above the beam top (running surface), y from the beam "
    "centre line. Values not in the paper are assumed (said so below).",
    (
        _f("car_mass", "kg", 28600.0, _T3 + ": mass of the head car 28.6 t (printed '28.6 mm'; "
           "model notes 2.5: tonnes). Includes the two bogies.", gt=0.0),
        _f("payload", "kg", 15400.0, "Passengers. Default: assumed, the load that makes the "
           "axle load equal to " + _T3 + "'s 11000 kg on 4 axles: 4 x 11000 - 28600.", ge=0.0),
        _f("bogie_mass", "kg", 5500.0, "Mass of one bogie (frame, motor, tires). Default: "
           "assumed, typical straddle-monorail bogie 5-6 t.", gt=0.0),
        Param("bogie_inertia", list, "kg m^2", default=[3500.0, 4500.0, 5500.0], gt=0.0,
              min_len=3, max_len=3, doc="Bogie roll, pitch, yaw inertia about its centre of "
              "mass. Default: assumed, a 5.5 t frame about 3 m x 2.5 m."),
        _f("car_length", "m", 15.5, _T3 + ": length of the head car (body inertia as a uniform "
           "box).", gt=0.0),
        _f("car_width", "m", 2.98, _T3 + ": width of the car body.", gt=0.0),
        _f("car_height", "m", 3.0, "Car body height for its inertia. Default: assumed.", gt=0.0),
        _f("car_com_height", "m", 1.9, "Centre of mass of the car body above the beam top. "
           "Default: assumed (floor above the bogies, body about 3 m high).", gt=0.0),
        _f("bogie_com_height", "m", 0.45, "Bogie centre of mass above the beam top. Default: "
           "assumed, near the running-wheel axle height.", gt=0.0),
        _f("bogie_distance", "m", 9.6, _T3 + ": distance of the two bogies.", gt=0.0),
        _f("running_axle_distance", "m", 1.5, _T3 + ": axle distance of the running wheels.", gt=0.0),
        _f("guide_axle_distance", "m", 2.5, _T3 + ": axle distance of the guide wheels.", gt=0.0),
        _f("beam_width", "m", 0.85, "Track beam width (model notes 1 / 2.5).", gt=0.0),
        _f("running_tire_y", "m", 0.2, "Lateral offset of the running tires from the beam "
           "centre (a tire each side of the axle). Default: assumed, on the 0.85 m beam top.", gt=0.0),
        _f("guide_z", "m", -0.25, "Height of the guide-wheel centres (on the upper beam "
           "sides). Default: assumed."),
        _f("stabilizing_z", "m", -1.1, "Height of the stabilizing-wheel centres (lower beam "
           "sides; the beam is 1.5 m high). Default: assumed."),
        _f("guide_preload", "N", 10e3, "Preload of each guide tire against the beam side. "
           "Default: pcsim.tire.NOMINAL_LOAD (assumed, about 1/5 of a running tire's load).", ge=0.0),
        _f("stabilizing_preload", "N", 10e3, "Preload of each stabilizing tire. Default: "
           "assumed, as the guide tires.", ge=0.0),
        _f("air_spring_y", "m", 1.0, "Lateral half distance of the two air springs. Default: "
           "assumed.", gt=0.0),
        _f("air_spring_z", "m", 1.0, "Air-spring height. Default: assumed.", gt=0.0),
        _f("air_spring_k_vertical", "N/m", 3.5e5, "Vertical stiffness of one air spring. "
           "Default: assumed, typical metro air spring 0.3-0.5 MN/m.", ge=0.0),
        _f("air_spring_k_horizontal", "N/m", 1.5e5, "Longitudinal and lateral stiffness of one "
           "air spring. Default: assumed, 0.1-0.2 MN/m.", ge=0.0),
        _f("air_spring_c_vertical", "N s/m", 2.0e4, "Vertical damping of one air spring "
           "(orifice). Default: assumed.", ge=0.0),
        _f("air_spring_c_horizontal", "N s/m", 2.0e3, "Horizontal damping of one air spring. "
           "Default: assumed.", ge=0.0),
        _f("lateral_damper", "N s/m", 3.0e4, "Secondary lateral damper, one per bogie. Default: "
           "assumed, typical 20-50 kN s/m.", ge=0.0),
        _f("traction_stiffness", "N/m", 5e6, "Longitudinal stiffness of the traction link. "
           "Default: assumed.", ge=0.0),
        _f("traction_damping", "N s/m", 5e4, "Longitudinal damping of the traction link. "
           "Default: assumed.", ge=0.0),
        _f("traction_z", "m", 0.8, "Traction-link height. Default: assumed.", gt=0.0),
        _f("pantograph_x", "m", 0.0, "Pantograph base position along the front bogie from its "
           "centre. Default: assumed, at the bogie centre."),
        _f("pantograph_z", "m", -0.4, "Height of the pantograph mechanism plane (and of the "
           "busbar's contact line). Default: assumed, below the beam top, at the busbar."),
        _f("busbar_y", "m", -0.505, "Lateral position of the busbar's contact surface (on the "
           "-y beam side, facing outward). Default: assumed, 80 mm outside the beam face "
           "(insulator bracket).", lt=0.0),
    ),
    active_when=("load.kind", "vehicle"),
    checks=(_check_vehicle, _check_vehicle_geometry),
)


# ---------------------------------------------------------------------------
# [track]

def _check_track(v: Values) -> Errors:
    """The generated band must be non-empty and resolved by the sampling step; the rough
    surfaces are surfaces, each named once."""
    rough = list(v["track.rough_surfaces"])
    bad = [s for s in rough if s not in ("running", "guiding", "stabilizing")]
    if bad or len(set(rough)) != len(rough):
        yield ("track.rough_surfaces", f"each of 'running', 'guiding', 'stabilizing' at most "
                                       f"once, got {rough!r}")
    lo, hi, dx = v["track.n_min"], v["track.n_max"], v["track.dx"]
    if lo >= hi:
        yield ("track.n_min", f"must be below track.n_max ({hi:g} cycles/m), got {lo:g}")
    elif dx >= 1 / (2 * hi):
        yield ("track.dx", f"must be below 1 / (2 track.n_max) = {1 / (2 * hi):g} m "
                           f"(Nyquist), got {dx:g}")


TRACK = Section(
    "track",
    "Track-beam irregularity (pcsim.irregularity): one random profile per surface (running, "
    "guiding, stabilizing) and beam side, from the paper's rational spectrum (Eq. 27, Table 2) "
    "or ISO 8608, left and right faces from a common alignment plus a width term.",
    (
        Param("spectrum", str, "-", default="table2", choices=("table2", "iso8608", "none"),
              doc="'table2': Eq. 27 with Table 2's alpha, beta, n per surface; 'iso8608': class "
                  "iso_class for every surface; 'none': smooth track."),
        Param("alpha_unit", str, "-", default="cm2", choices=("cm2", "m2", "mm2"), doc=(
            "Unit of Table 2's alpha. Default 'cm2' (model notes 2.6: read in m^2 Table 2 "
            "gives 45-75 mm rms, not credible for a precast beam; in cm^2 0.45-0.75 mm).")),
        Param("iso_class", str, "-", default="A", choices=tuple("ABCDEFGH"), doc=(
            "ISO 8608 class for spectrum = 'iso8608' (geometric-mean class value, waviness "
            "2). Default A.")),
        _f("n_min", "1/m", 0.02, "Lowest spatial frequency generated. Default: assumed, "
           "wavelengths up to 50 m (about two spans).", gt=0.0),
        _f("n_max", "1/m", 4.0, "Highest spatial frequency generated. Default: assumed, "
           "0.25 m wavelengths (shorter ones are filtered by the tire contact patch).", gt=0.0),
        _f("dx", "m", 0.0125, "Profile sampling step. Default: 20 samples per shortest "
           "wavelength (n_max = 4/m): the tires read the profile by cubic Hermite "
           "interpolation (C1), which then follows a sinusoid of that wavelength within "
           "0.05 % of its amplitude (5 samples, dx = 0.05 m: 5 %), and its curvature jumps "
           "at the samples, kinks in the tire forces' rates that IDA's error test resolves "
           "step by step, are 2.7x smaller (car at 80 km/h: 10-11 % fewer steps; README).",
           gt=0.0),
        Param("method", str, "-", default="ifft", choices=("ifft", "harmonic"), doc=(
            "Generator: inverse FFT (default) or harmonic superposition.")),
        Param("seed", int, "-", default=1, ge=0, doc="Random seed (numpy.random.Generator)."),
        _f("width_psd_ratio", "-", 0.1, "Spectrum of the left-right difference over the "
           "alignment's. Default: pcsim.irregularity.DEFAULT_WIDTH_PSD_RATIO (assumed; faces "
           "correlated at 0.95).", ge=0.0),
        _f("scale", "-", 1.0, "Factor on every random profile (0 switches the random "
           "irregularity off).", ge=0.0),
        Param("rough_surfaces", list, "-", default=["running", "guiding", "stabilizing"],
              item=str, max_len=3, pattern=r"running|guiding|stabilizing",
              pattern_text="be running, guiding or stabilizing", doc=(
            "Surfaces that carry the random roughness (the others are smooth; each surface's "
            "realisation is the same whichever others are on, so one path can be run alone "
            "for source attribution: study.attribution_paths). Default: all three.")),
        _f("beam_span", "m", 22.0, "Track-beam span length for the deterministic parts "
           "below. Default: model notes 1, simply supported spans of about 20-22 m.", gt=0.0),
        _f("span_sag", "m", 0.0, "Amplitude of a half-sine sag of the running surface in "
           "every beam span (creep and dead-load deflection; pcsim.irregularity."
           "span_deflection). Default 0: off.", ge=0.0),
        _f("span_lateral", "m", 0.0, "Amplitude of a half-sine lateral bow of the beam "
           "(guiding and stabilizing faces together) in every span. Default 0: off."),
        _f("joint_step", "m", 0.0, "Height step of the running surface at each beam joint "
           "(alternating +-step/2, C1 cosine ramps 0.5 m long; pcsim.irregularity."
           "joint_irregularity). Default 0: off."),
    ),
    active_when=("load.kind", "vehicle"),
    checks=(_check_track,),
)


# ---------------------------------------------------------------------------
# [track_beam]

def _check_track_beam(v: Values) -> Errors:
    """Flexible girders carry the busbar by its elastic supports, on the whole busbar."""
    if v["track_beam.model"] != "flexible":
        return
    w = v["busbar.window_spans"]
    if 0 < w < v["busbar.n_spans"]:
        yield ("busbar.window_spans", "a busbar on flexible girders (track_beam.model = "
                                      "'flexible') cannot be a travelling window; set 0")
    if v["track_beam.busbar_mounting"] == "beam":
        for key in ("busbar.left_end", "busbar.right_end"):
            if v[key] != "free":
                yield (key, f"must be 'free' on flexible girders (the end hangs on its elastic "
                            f"support, which moves with the girder), got {v[key]!r}")
        if v["busbar.rigid_supports"]:
            yield ("busbar.rigid_supports", "must be false on flexible girders (a rigid "
                                            "support is pinned in space)")


TRACK_BEAM = Section(
    "track_beam",
    "The track beam as the structure the car runs on and the busbar hangs on. The beam's "
    "lateral geometry is the part common to the left and right faces of the guiding and "
    "stabilizing surfaces ([track]: the random alignment and the span bow; the section is "
    "rigid in its plane, so a common shift of both faces moves the whole section); the width "
    "term between the faces is each face's own roughness. The busbar's insulator brackets "
    "are bolted to the beam and follow its lateral geometry at the busbar's height "
    "(vehicle.pantograph_z), interpolated between the guiding and stabilizing levels "
    "(pcsim.model.bracket_line). Pinned or clamped busbar ends and rigid supports are pinned to "
    "their brackets.",
    (
        Param("model", str, "-", default="rigid", choices=("rigid", "flexible"), doc=(
            "'rigid': the beam does not deflect under the car (its geometry is the track "
            "input); 'flexible': simply supported girders of length track.beam_span (joints at "
            "x = k beam_span) as beam finite elements in vertical and lateral bending on their "
            "bearings (pcsim.model, cpp girders.hpp): every tire loads the girder under it and "
            "reads its deflection, the busbar's brackets move with it. Torsion is left out: "
            "the guide and stabilizing forces' moments about the section's centre (kN m) "
            "twist a solid 0.85 x 1.5 m section (GJ about 3e9 N m^2, first torsion mode about "
            "40 Hz) by microradians, micrometres at the busbar.")),
        Param("busbar_mounting", str, "-", default="beam", choices=("beam", "fixed"), doc=(
            "'beam': the brackets follow the beam's lateral geometry, as a busbar bolted to "
            "the beam does (model notes 1); 'fixed': the brackets are fixed in space, the "
            "beam's alignment then acts as an offset between bogie and busbar (pcsim before "
            "0.2; for comparison only).")),
        _f("girder_height", "m", 1.5, "Height of the girder's section (its width is "
           "vehicle.beam_width). Default: model notes 1, 850 mm x 1500 mm PC track beam; solid "
           "rectangle assumed.", gt=0.0),
        _f("youngs_modulus", "Pa", 3.45e10, "Girder concrete's modulus of elasticity. "
           "Default: C50 concrete, GB 50010 Table 4.1.5 (3.45e4 N/mm^2); prestressed track "
           "beams are C50-C60.", gt=0.0),
        _f("density", "kg/m^3", 2550.0, "Girder's density (mass per length = density x "
           "width x height). Default: EN 1991-1-1 Table A.1, reinforced and prestressed "
           "concrete 25 kN/m^3.", gt=0.0),
        _f("damping_ratio", "-", 0.01, "Modal damping ratio of the girders, as Rayleigh "
           "damping (of the girder's own matrices) matched at the first and third bending "
           "modes of a simply supported span in each plane. On the bearing springs the modes "
           "keep it at mode 1; modes 2 and 3 have 0.61 % and 0.93 % (vertical), 0.61 % and "
           "0.88 % (lateral) at the defaults, the bearings' undamped share of the strain "
           "energy (tests/python/test_track_beam.py). Default: "
           "EN 1991-2 Table 6.6, prestressed concrete spans of 20 m and more: 1.0 %.", ge=0.0,
           lt=1.0),
        _f("bearing_stiffness_vertical", "N/m", 5e9, "Vertical stiffness of the bearing at "
           "each girder end. Default: assumed, a laminated elastomeric or pot bearing "
           "(1-10 GN/m): the girder is then simply supported to 0.1 % of its deflection.",
           gt=0.0),
        _f("bearing_stiffness_lateral", "N/m", 1e9, "Lateral stiffness of each girder end's "
           "bearing and stopper. Default: assumed (about 1 GN/m).", gt=0.0),
        Param("elements_per_girder", int, "-", default=22, ge=2, doc=(
            "Beam elements per girder and plane. Default 22: 1 m elements on a 22 m girder "
            "(the first three bending frequencies of each plane within 0.01 % of the exact "
            "simply supported ones; tests/python/test_track_beam.py).")),
        Param("girder_probes", bool, "-", default=True, doc=(
            "Output each girder's midspan deflection, vertical and lateral "
            "(girder_z_K_deflection_0, girder_y_K_deflection_0 for girder K from x = K "
            "beam_span).")),
    ),
    active_when=("load.kind", "vehicle"),
    checks=(_check_track_beam,),
)


# ---------------------------------------------------------------------------
# [contact]

CONTACT = Section(
    "contact",
    "Penalty contact between the oscillator's contact strip and the busbar "
    "(used only with load.kind = 'oscillator'). Contact force "
    "F = max(0, stiffness * d + damping * d') while the penetration d > 0, else 0, "
    "with d = y_strip - y_busbar - gap0; F pushes the busbar in +y and the strip in -y.",
    (
        Param("stiffness", float, "N/m", default=50e3, gt=0.0, doc=(
            "Penalty stiffness. Default 50 kN/m: the usual choice in the field for "
            "pantograph-catenary penalty contact.")),
        Param("damping", float, "N s/m", default=0.0, ge=0.0, doc=(
            "Penalty damping. Default: none.")),
        Param("gap0", float, "m", default=0.0, doc=(
            "Gap between contact strip and busbar when both are at y = 0; positive "
            "= apart, negative = initial overlap. Default: touching.")),
    ),
)


# ---------------------------------------------------------------------------
# [output]

OUTPUT = Section(
    "output",
    "What goes into the results file (format fixed: NetCDF-3 results.nc plus "
    "summary.json).",
    (
        Param("state", bool, "-", default=False, doc=(
            "Also store the full state vector (all degrees of freedom and their "
            "rates) at every output time. Default false: files stay small.")),
    ),
)


# ---------------------------------------------------------------------------
# [evaluation]  (one evaluation for `pcsim run`'s summary.json, studies and sweeps)

_NAME = r"[A-Za-z0-9][A-Za-z0-9_+-]*"
_NAME_TEXT = "be a name of letters, digits, _ + - (starting with a letter or digit)"
_TEXT = r"(?s).*"


def _check_evaluation(v: Values) -> Errors:
    """Each peak band `[f_low, f_high]` needs f_low < f_high <= `evaluation.spectrum_fmax_hz`;
    `evaluation.fm_min_N` < `fm_max_N` when both are set; `evaluation.loss_percent_max` is
    -1 (not checked) or >= 0. (Whether the excluded spans
    leave a section is decided when a run with a contact force is evaluated: a busbar
    without one, e.g. a moving-force verification case, needs no section.)"""
    fmax = v["evaluation.spectrum_fmax_hz"]
    for key in ("evaluation.low_peak_band_hz", "evaluation.mid_peak_band_hz"):
        lo, hi = v[key]
        if not lo < hi <= fmax:
            yield (key, f"need f_low < f_high <= evaluation.spectrum_fmax_hz ({fmax:g} Hz), "
                        f"got [{lo:g}, {hi:g}]")
    lo, hi = v["evaluation.fm_min_N"], v["evaluation.fm_max_N"]
    if lo > 0 and hi > 0 and lo >= hi:
        yield ("evaluation.fm_min_N", f"must be below evaluation.fm_max_N ({hi:g} N), got {lo!r}")
    loss = v["evaluation.loss_percent_max"]
    if loss < 0 and loss != -1:
        yield ("evaluation.loss_percent_max", f"must be -1 (not checked) or >= 0 %, got {loss!r}")


EVALUATION = Section(
    "evaluation",
    "How a run is evaluated, alike by `pcsim run` (summary.json), `pcsim study` and "
    "`pcsim sweep`: the contact-force indices of the field (EN 50317 measurement, "
    "EN 50318 simulation, EN 50367 acceptance) over a section of the busbar located by "
    "position (whole spans between supports, the spans next to the busbar's ends left "
    "out), after a zero-phase low-pass; the spectrum of the pantograph-head "
    "acceleration over the same section; and an acceptance table against limits. "
    "Changing this section never makes results stale: a study re-evaluates its cases "
    "with `--report-only`.",
    (
        Param("exclude_start_spans", int, "-", default=1, ge=0, doc=(
            "Spans at the start of the busbar (x = 0 on) left out of the evaluated "
            "section, which is whole spans between supports, located by the contact "
            "point's position. EN 50318 practice evaluates such an analysis section away "
            "from the model's ends, where its end conditions act. Default 1 span: measured "
            "on the study case (examples/chongqing_line3.toml, seed 1, 20 and 80 km/h), "
            "the mean and SD of the filtered force per 2.5 m in the first span lie within "
            "the range of the later spans' (the run starts from the static equilibrium in "
            "steady motion: there is no entry transient to wait out), so one span, that "
            "of the pinned end, is enough.")),
        Param("exclude_end_spans", int, "-", default=1, ge=0, doc=(
            "Spans at the end of the busbar left out of the evaluated section: the end's "
            "reflections and the strip's exit; the section never reaches past the "
            "busbar, so a sample beyond its end cannot enter. Default 1 span, as at the "
            "start (EN 50318 practice: a section clear of both ends).")),
        Param("lowpass_hz", float, "Hz", default=20.0, ge=0.0, doc=(
            "Cut-off of the zero-phase low-pass (4th-order Butterworth, forward-backward) "
            "applied to the contact force, where the strip is on the busbar, before its "
            "indices; 0 = unfiltered. Default 20 Hz: the 0-20 Hz band of EN 50317 / "
            "EN 50367 practice.")),
        Param("loss_threshold_N", float, "N", default=0.0, doc=(
            "Contact force at or below which contact counts as lost. Default 0 N: a "
            "penalty contact carries no force exactly when the strip and busbar part.")),
        Param("histogram_bin_N", float, "N", default=0.5, gt=0.0, doc=(
            "Bin width of the contact-force histogram. Default: assumed, 0.5 N (about "
            "a tenth of the study's sigma of a few N).")),
        Param("force_signal", str, "-", default="contact_force", pattern=_NAME,
              pattern_text=_NAME_TEXT, doc="Output signal holding the contact force."),
        Param("position_signal", str, "-", default="contact_x", pattern=_NAME,
              pattern_text=_NAME_TEXT, doc=(
                  "Output signal holding the contact point's position along the busbar "
                  "(m). Where a run lacks it, load.x0 + load.speed * t is used.")),
        Param("spectrum_signal", str, "-", default="pantograph_a1", pattern=_NAME,
              pattern_text=_NAME_TEXT, doc=(
                  "Output signal whose spectrum is taken: the pantograph-head lateral "
                  "acceleration (paper Figs. 18-21). Default pantograph_a1: the "
                  "acceleration of the top mass (contact strip) of the two-mass "
                  "oscillator; the vehicle study sets car_head_ay.")),
        Param("spectrum_fmax_hz", float, "Hz", default=50.0, gt=0.0, doc=(
            "Upper end of the plotted and searched spectrum. Default: 50 Hz as in the "
            "paper's Figs. 18-21.")),
        Param("spectrum_taper", str, "-", default="hann",
              choices=("hann", "boxcar", "hamming", "blackman", "flattop"), doc=(
                  "Data window of the amplitude spectrum. Default: Hann (peak frequency "
                  "and amplitude interpolated exactly between bins for one sine, "
                  "Grandke's formula).")),
        Param("spectrum_detrend", str, "-", default="linear",
              choices=("none", "constant", "linear"), doc=(
                  "Detrending before the amplitude spectrum. Default: linear, so a slow "
                  "drift does not leak into the lowest bins.")),
        Param("spectrum_log", bool, "-", default=False, doc=(
            "Plot spectra on a logarithmic amplitude axis. Default false (linear, as the "
            "paper's figures).")),
        Param("peak_prominence", float, "-", default=0.05, gt=0.0, le=1.0, doc=(
            "Least prominence of a reported spectral peak, as a fraction of the largest "
            "amplitude in the searched band (one peak per resonance besides: see "
            "pcsim.metrics.spectra.HALF_POWER_PROMINENCE). Default: assumed, 5 %.")),
        Param("n_peaks", int, "-", default=3, ge=1, doc=(
            "Main peaks reported per case in 0 .. spectrum_fmax_hz. Default 3 (the paper "
            "names two or three per speed).")),
        Param("low_peak_band_hz", list, "Hz", default=[0.1, 3.0], ge=0.0, min_len=2,
              max_len=2, doc=(
                  "Band searched for the low-frequency peak that moves with the speed. "
                  "Default: around the paper's 0.27 to 1.19 Hz (20 to 80 km/h).")),
        Param("mid_peak_band_hz", list, "Hz", default=[7.0, 12.0], ge=0.0, min_len=2,
              max_len=2, doc=(
                  "Band searched for the peak near 9.2 Hz. Default: around the paper's "
                  "9.05 to 9.47 Hz.")),
        Param("fm_min_N", float, "N", default=0.0, ge=0.0, doc=(
            "Acceptance: least mean contact force Fm; 0 = not checked. EN 50367 gives "
            "the Fm range for overhead lines by speed; no standard covers a monorail "
            "busbar, so the user sets it (with limits_source). Default 0: not checked.")),
        Param("fm_max_N", float, "N", default=0.0, ge=0.0, doc=(
            "Acceptance: largest mean contact force Fm; 0 = not checked (as fm_min_N).")),
        Param("std_over_mean_max", float, "-", default=0.3, ge=0.0, doc=(
            "Acceptance: largest sigma / Fm; 0 = not checked. Default 0.3: EN 50367 "
            "(sigma_max = 0.3 Fm).")),
        Param("stat_min_min_N", float, "N", default=0.0, doc=(
            "Acceptance: Fm - 3 sigma must exceed this. Default 0 N: EN 50367 / EN 50119 "
            "(the statistical minimum positive: no contact loss expected).")),
        Param("check_stat_min", bool, "-", default=True, doc=(
            "Whether the Fm - 3 sigma criterion is checked. Default true (EN 50367).")),
        Param("fmax_max_N", float, "N", default=0.0, ge=0.0, doc=(
            "Acceptance: largest contact force Fmax; 0 = not checked. Default 0: EN 50119 "
            "sets Fmax for overhead lines only; the user sets it (with limits_source).")),
        Param("loss_percent_max", float, "%", default=-1.0, ge=-1.0, doc=(
            "Acceptance: largest contact loss in % of the section's time; -1 = not "
            "checked. Default -1: the loss limits of EN 50367 (arcing, NQ) are for "
            "measured arcing, not for the penalty contact's loss; the user sets it.")),
        Param("limits_source", str, "-", default="", pattern=_TEXT, pattern_text="be text",
              doc=("Where the limits the user set (fm_min_N, fm_max_N, fmax_max_N, "
                   "loss_percent_max, or a changed default) come from; printed beside "
                   "them in the acceptance table. Default empty: 'user setting'.")),
    ),
    checks=(_check_evaluation,),
)


# ---------------------------------------------------------------------------
# [limits]

LIMITS = Section(
    "limits",
    "Resource limits, checked before a run starts (pcsim run, pcsim modes, "
    "pcsim.simulate). The memory a run needs is estimated from the model size "
    "(unknowns 4 * (elements + 1) + 2 * masses, Jacobian nonzeros about 28 per node, "
    "36 with the contact) and the output (samples x signals, plus the state vector with "
    "output.state = true); see pcsim.resources.estimate_memory. A configuration whose "
    "estimate exceeds the limit is refused (exit code 2) with the estimate in the message.",
    (
        Param("max_memory_gb", float, "GB", default=4.0, ge=0.0, doc=(
            "Largest estimated memory (1 GB = 1e9 bytes) a run may need; 0 = no limit. "
            "Default 4 GB: assumed, far above every example and verification case (below "
            "0.01 GB each) and below the memory of a small workstation, so that a mistyped "
            "element count or output interval is refused instead of exhausting the "
            "machine.")),
    ),
)


SCHEMA = Schema((SIMULATION, SOLVER, BUSBAR, LOAD, OSCILLATOR, PANTOGRAPH, VEHICLE, TRACK,
                 TRACK_BEAM, CONTACT, OUTPUT, LIMITS, EVALUATION))
