"""Errors of the C++ core, mapped onto the configuration keys they concern.

The core checks its inputs again and throws ``std::invalid_argument`` (a ``ValueError`` in
Python) with messages such as ``"busbar: EI must be > 0"`` or
``"simulation.output_interval: more than 5e7 output samples requested"``.  A validated
configuration should never reach those checks; when one does, :func:`config_error_from_core`
turns the message into a :class:`~pcsim.config.ConfigError` keyed by the dotted name of the
field it concerns, so that it is reported like every other configuration error.
"""

from __future__ import annotations

import re

from .config import SCHEMA, ConfigError

__all__ = ["config_error_from_core"]

# Message prefixes of the core -> configuration section.
_SECTION_OF_PREFIX = {
    "busbar": "busbar",
    "busbar window": "busbar",
    "busbar modes": "busbar",
    "moving force": "load",
    "oscillator": "oscillator",
    "contact": "contact",
    "solver": "solver",
    "simulation": "simulation",
    "output_times": "simulation",
}
# Field named by a prefix when the message itself names none.
_DEFAULT_KEY = {
    "busbar window": "busbar.window_spans",
    "busbar modes": "busbar.modal_cutoff_hz",
    "output_times": "simulation.output_interval",
}
_DOTTED = re.compile(r"([a-z_]+)\.([A-Za-z_][A-Za-z0-9_]*)$")


# Multibody bodies built from the configuration -> the key that sets their mass or section.
_BODY_KEY = {
    "base": "pantograph.base_mass",
    "head_base": "pantograph.head_mass",
    "strip_base": "pantograph.strip_mass",
    "lower_frame": "pantograph.lower_frame_diameter",
    "upper_frame": "pantograph.upper_frame_diameter",
    "support_rod": "pantograph.support_rod_diameter",
    "steady_rod": "pantograph.steady_rod_diameter",
    "car_body": "vehicle.car_mass",
    "front_bogie": "vehicle.bogie_mass",
    "rear_bogie": "vehicle.bogie_mass",
}
_BODY = re.compile(r"body '([A-Za-z0-9_]+)'")


def _key_of(prefix: str, rest: str) -> str:
    body = _BODY.fullmatch(prefix)
    if body and body.group(1) in _BODY_KEY:
        return _BODY_KEY[body.group(1)]
    m = _DOTTED.match(prefix)
    if m:
        try:
            SCHEMA.param(prefix)
            return prefix
        except KeyError:
            pass
    section = _SECTION_OF_PREFIX.get(prefix)
    if section is None:
        return prefix or "<model>"
    names = {p.name for p in SCHEMA.section(section).params}
    for word in re.findall(r"[A-Za-z_][A-Za-z0-9_]*", rest):
        if word in names:
            return f"{section}.{word}"
    return _DEFAULT_KEY.get(prefix, section)


def config_error_from_core(exc: BaseException, source: str = "<dict>") -> ConfigError:
    """A :class:`ConfigError` for a ``ValueError`` raised while building or running a model."""
    if isinstance(exc, ConfigError):
        return exc
    message = str(exc).strip() or type(exc).__name__
    prefix, sep, rest = message.partition(": ")
    if not sep:
        prefix, rest = "", message
    key = _key_of(prefix, rest)
    return ConfigError([(key, f"{rest} (refused by the simulation core)")], source)
