"""Declaration machinery for configuration parameters.

A configuration is a set of *sections* (TOML tables), each holding scalar or
list parameters.  Every parameter is declared exactly once as a :class:`Param`
inside a :class:`Section`; the resulting :class:`Schema` is the single source
of truth for validation, TOML output and the generated Markdown reference.

The declarations themselves live in :mod:`pcsim.config.parameters`.
"""

from __future__ import annotations

import difflib
import math
import numbers
import re
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "REQUIRED",
    "ConfigError",
    "Param",
    "Section",
    "Schema",
    "Values",
    "format_value",
]


class _Required:
    """Sentinel type for parameters without a default."""

    _instance = None

    def __new__(cls):
        # Singleton, so ``default is REQUIRED`` is reliable.
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()

# Parameter types supported by the flat TOML structure.  ``list`` means
# "list of float" unless ``Param.item`` names int or str.
_TYPES = (float, int, str, bool, list)
_ITEM_TYPES = (float, int, str)
_TYPE_NAMES = {float: "float", int: "int", str: "string", bool: "bool", list: "list of float"}


class ConfigError(ValueError):
    """Invalid configuration.

    ``errors`` is the list of ``(dotted_key, reason)`` pairs; ``str(error)``
    is one ``"key: reason"`` line per error, so every problem of a file is
    reported at once.  ``source`` names where the configuration came from.
    """

    def __init__(self, errors: Iterable[tuple[str, str]], source: str = "<dict>"):
        self.errors: list[tuple[str, str]] = list(errors)
        self.source = source
        super().__init__("\n".join(f"{key}: {reason}" for key, reason in self.errors))


def format_value(value: Any) -> str:
    """Render a user-supplied value for an error message (TOML spelling)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, (list, tuple)):
        text = "[" + ", ".join(format_value(v) for v in value) + "]"
        return text if len(text) <= 60 else text[:57] + "...]"
    return repr(value)


_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


def _short_int(value: Any) -> str:
    """An over-long number for a message, abbreviated (10**400 has 401 digits)."""
    text = repr(value)
    return text if len(text) <= 30 else f"{text[:12]}...({len(text)} characters)"


def _is_number(value: Any) -> bool:
    # bool is an int subclass in Python, but `true` is never a valid number.
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True)
class Param:
    """One configuration parameter.

    Parameters
    ----------
    name : key inside its section.
    type : ``float``, ``int``, ``str`` (an enumeration with ``choices``, or free
        text matching ``pattern``), ``bool`` or ``list`` (of ``item``).
    unit : SI unit string, ``"-"`` for dimensionless.
    doc : description; state the basis of the default here.
    default : default value, or :data:`REQUIRED`.
    gt, ge, lt, le : bounds (exclusive / inclusive); applied to each element
        of a list.
    choices : allowed values of a ``str`` parameter.
    pattern : regular expression a free-text ``str`` parameter (or each ``str``
        list element) must match in full; ``pattern_text`` says it in words.
    item : element type of a ``list``: ``float`` (default), ``int`` or ``str``.
    min_len, max_len : allowed list lengths.
    note : explanation appended to a bound violation message.
    alternative_for : makes this key an alternative spelling, in another
        unit, of the parameter ``alternative_for`` of the same section.  At
        most one key of such a group may be given; the value is converted
        with ``primary = value / per_primary`` and only the primary is stored.
    per_primary : how many of this key's units make one primary unit, e.g.
        3.6 for km/h against m/s (see ``alternative_for``).
    """

    name: str
    type: type
    unit: str
    doc: str
    default: Any = REQUIRED
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple[str, ...] | None = None
    min_len: int | None = None
    max_len: int | None = None
    note: str = ""
    alternative_for: str | None = None
    per_primary: float = 1.0
    pattern: str | None = None
    pattern_text: str = ""
    item: type = float

    def __post_init__(self) -> None:
        # Catch declaration mistakes at import time rather than at use.
        if self.type not in _TYPES:
            raise TypeError(f"{self.name}: unsupported parameter type {self.type!r}")
        if self.item not in _ITEM_TYPES or (self.item is not float and self.type is not list):
            raise TypeError(f"{self.name}: item must be float, int or str, and only for lists")
        if self.choices is not None and self.type is not str:
            raise TypeError(f"{self.name}: only str parameters take choices")
        texts = self.type is str or (self.type is list and self.item is str)
        if texts != ((self.choices is not None) != (self.pattern is not None)):
            raise TypeError(f"{self.name}: str parameters need choices or a pattern "
                            "(exactly one; and only str parameters take them)")
        if self.gt is not None and self.ge is not None:
            raise TypeError(f"{self.name}: give gt or ge, not both")
        if self.lt is not None and self.le is not None:
            raise TypeError(f"{self.name}: give lt or le, not both")
        if self.alternative_for is not None and self.default is not REQUIRED:
            raise TypeError(f"{self.name}: alternative keys take the primary's default")
        if self.default is not REQUIRED:
            value, problems = self.validate(self.default)
            if problems:
                raise TypeError(f"{self.name}: invalid default: {problems}")
            # Store the normalised form (float, tuple) so defaults are immutable.
            object.__setattr__(self, "default", value)

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def type_name(self) -> str:
        if self.type is list and self.item is not float:
            return "list of " + _TYPE_NAMES[self.item]
        return _TYPE_NAMES[self.type]

    def _check_text(self, value: Any) -> tuple[Any, str | None]:
        """Validate one free-text string (scalar or list element) -> (value, reason)."""
        if not isinstance(value, str):
            return None, f"expected a string, got {format_value(value)}"
        if not re.fullmatch(self.pattern, value):
            what = self.pattern_text or f"match {self.pattern!r}"
            return None, f"must {what}, got {format_value(value)}"
        return value, None

    def bounds_text(self) -> str:
        """Bounds as text, e.g. ``"> 0"`` or ``">= 1 and <= 5"`` (no unit)."""
        parts = []
        for op, bound in ((">", self.gt), (">=", self.ge), ("<", self.lt), ("<=", self.le)):
            if bound is not None:
                parts.append(f"{op} {bound:g}")
        return " and ".join(parts)

    def _unit_suffix(self) -> str:
        return "" if self.unit == "-" else f" {self.unit}"

    def _check_scalar_number(self, value: Any) -> tuple[Any, str | None]:
        """Validate one number (scalar or list element) -> (value, reason)."""
        kind = self.item if self.type is list else self.type
        if kind is int:
            if not isinstance(value, numbers.Integral) or isinstance(value, bool):
                return None, f"expected an integer, got {format_value(value)}"
            value = int(value)
            # The core stores integers as 64-bit; TOML integers are 64-bit too.
            if not _INT64_MIN <= value <= _INT64_MAX:
                return None, f"must fit in a 64-bit integer, got {_short_int(value)}"
        else:
            if not _is_number(value):
                return None, f"expected a number, got {format_value(value)}"
            try:
                value = float(value)
            except (OverflowError, ValueError):  # e.g. 10**400 from Python
                return None, f"must be finite, got {_short_int(value)}"
            if not math.isfinite(value):
                return None, f"must be finite, got {format_value(value)}"
            # Subnormal numbers (5e-324) pass "> 0" but are no physical value: they lose
            # precision and overflow anything divided by them.
            if value != 0.0 and abs(value) < sys.float_info.min:
                return None, (f"must be 0 or at least {sys.float_info.min:.3g} in magnitude "
                              f"(a subnormal number), got {format_value(value)}")
        ok = (
            (self.gt is None or value > self.gt)
            and (self.ge is None or value >= self.ge)
            and (self.lt is None or value < self.lt)
            and (self.le is None or value <= self.le)
        )
        if not ok:
            note = f" ({self.note})" if self.note else ""
            return None, (
                f"must be {self.bounds_text()}{self._unit_suffix()}{note}, "
                f"got {format_value(value)}"
            )
        return value, None

    def validate(self, value: Any) -> tuple[Any, list[tuple[str, str]]]:
        """Check and normalise ``value``.

        Returns ``(normalised_value, problems)`` where ``problems`` is a list
        of ``(key_suffix, reason)``; the suffix is ``""`` or ``"[i]"`` for a
        list element.  Lists are normalised to tuples (of float unless ``item``
        says int or str).
        """
        if self.type is bool:
            if not isinstance(value, bool):
                return None, [("", f"expected true or false, got {format_value(value)}")]
            return value, []
        if self.type is str and self.pattern is not None:
            checked, reason = self._check_text(value)
            return checked, ([("", reason)] if reason else [])
        if self.type is str:
            if not isinstance(value, str) or value not in self.choices:
                allowed = ", ".join(repr(c) for c in self.choices)
                return None, [("", f"must be one of {allowed}, got {format_value(value)}")]
            return value, []
        if self.type is list:
            # Accept tuples and numpy arrays too, for overrides from Python.
            if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
                what = "strings" if self.item is str else "numbers"
                return None, [("", f"expected a list of {what}, got {format_value(value)}")]
            items = list(value)
            problems = []
            if (self.min_len is not None and len(items) < self.min_len) or (
                self.max_len is not None and len(items) > self.max_len
            ):
                problems.append(("", f"expected {self.length_text()} values, got {len(items)}"))
            out = []
            check = self._check_text if self.item is str else self._check_scalar_number
            for i, item in enumerate(items):
                checked, reason = check(item)
                if reason:
                    problems.append((f"[{i}]", reason))
                out.append(checked)
            return (None if problems else tuple(out)), problems
        checked, reason = self._check_scalar_number(value)
        return checked, ([("", reason)] if reason else [])

    def length_text(self) -> str:
        """Allowed list length as text, e.g. ``"1 to 2"``."""
        lo, hi = self.min_len, self.max_len
        if lo is not None and hi is not None:
            return f"{lo}" if lo == hi else f"{lo} to {hi}"
        if lo is not None:
            return f"at least {lo}"
        if hi is not None:
            return f"at most {hi}"
        return "any number of"


# A consistency check receives the validated values and yields
# (dotted_key, reason) pairs.  Its docstring goes into the reference docs.
Check = Callable[["Values"], Iterable[tuple[str, str]]]


@dataclass(frozen=True)
class Section:
    """A TOML table of parameters.

    ``active_when=("load.kind", "oscillator")`` makes the section conditional:
    it may be omitted unless that key has that value.  A section that is
    present is always validated in full.  ``checks`` are consistency checks
    (possibly across sections) whose messages name keys of this section.
    """

    name: str
    doc: str
    params: tuple[Param, ...]
    active_when: tuple[str, Any] | None = None
    checks: tuple[Check, ...] = ()

    def __post_init__(self) -> None:
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise TypeError(f"[{self.name}]: duplicate parameter names")
        for p in self.params:
            if p.alternative_for is not None:
                primary = self.param(p.alternative_for)
                if primary.alternative_for is not None or primary.type is not float:
                    raise TypeError(f"{p.name}: alternative_for must name a float primary")

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def primary_params(self) -> tuple[Param, ...]:
        """Parameters that are stored (alternative spellings excluded)."""
        return tuple(p for p in self.params if p.alternative_for is None)

    def alternatives(self, name: str) -> tuple[Param, ...]:
        return tuple(p for p in self.params if p.alternative_for == name)

    def group(self, name: str) -> tuple[str, ...]:
        """Names of the alternative group ``name`` belongs to (primary first)."""
        primary = self.param(name).alternative_for or name
        return (primary,) + tuple(p.name for p in self.alternatives(primary))


class _Unavailable(Exception):
    """Raised by :class:`Values` for a key that failed validation or is absent."""


class Values:
    """Read-only view of validated values for consistency checks.

    Looking up a key that is missing (because it failed its own validation
    or its section is absent) aborts the check silently, so one bad value
    does not produce a cascade of follow-up errors.
    """

    def __init__(self, values: Mapping[str, Mapping[str, Any]]):
        self._values = values

    def __getitem__(self, dotted: str) -> Any:
        section, _, key = dotted.partition(".")
        try:
            return self._values[section][key]
        except KeyError:
            raise _Unavailable(dotted) from None

    def __contains__(self, dotted: str) -> bool:
        section, _, key = dotted.partition(".")
        return key in self._values.get(section, {})

    def has_section(self, name: str) -> bool:
        return name in self._values


def _unknown(kind: str, name: str, known: list[str]) -> str:
    # Compare case-insensitively so 'ei' suggests 'EI'.
    lowered = {k.lower(): k for k in known}
    close = difflib.get_close_matches(name.lower(), list(lowered), n=1)
    hint = f"did you mean {lowered[close[0]]!r}? " if close else ""
    return f"unknown {kind} ({hint}known {kind}s: {', '.join(known)})"


@dataclass(frozen=True)
class Schema:
    """The full set of sections; validates raw (e.g. TOML-parsed) data."""

    sections: tuple[Section, ...]
    _index: dict[str, Section] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = {s.name: s for s in self.sections}
        if len(index) != len(self.sections):
            raise TypeError("duplicate section names")
        object.__setattr__(self, "_index", index)

    def section(self, name: str) -> Section:
        return self._index[name]

    def param(self, dotted: str) -> Param:
        """Declaration of ``"section.key"``; KeyError if unknown."""
        section, _, key = dotted.partition(".")
        return self._index[section].param(key)

    def keys(self, include_alternatives: bool = True) -> Iterator[str]:
        """All dotted keys in declaration order."""
        for s in self.sections:
            for p in s.params:
                if include_alternatives or p.alternative_for is None:
                    yield f"{s.name}.{p.name}"

    # -- validation ---------------------------------------------------------

    def validate(self, data: Any, source: str = "<dict>") -> dict[str, dict[str, Any]]:
        """Validate raw nested data and fill defaults.

        Returns ``{section: {key: value}}`` in declaration order, with lists
        as tuples and alternative keys converted to their primary.  Sections
        that are conditional, inactive and absent are left out.  Raises
        :class:`ConfigError` listing every problem found.
        """
        errors: list[tuple[str, str]] = []
        if not isinstance(data, Mapping):
            raise ConfigError([("<config>", f"expected a table, got {format_value(data)}")], source)

        known = [s.name for s in self.sections]
        for name, raw in data.items():
            if name not in self._index:
                if isinstance(raw, Mapping):
                    errors.append((str(name), _unknown("section", str(name), known)))
                else:
                    errors.append((str(name), "unknown top-level key; parameters belong in a "
                                               f"section, one of: {', '.join(known)}"))

        values: dict[str, dict[str, Any]] = {}
        deferred = []
        for section in self.sections:
            raw = data.get(section.name)
            if raw is None and section.active_when is not None:
                deferred.append(section)  # decide once the condition is known
                continue
            if raw is None:
                raw = {}
            if not isinstance(raw, Mapping):
                errors.append((section.name, f"expected a table, got {format_value(raw)}"))
                continue
            values[section.name] = self._validate_section(section, raw, errors, "")

        for section in deferred:
            key, wanted = section.active_when
            s_name, _, k_name = key.partition(".")
            wanted_set = wanted if isinstance(wanted, tuple) else (wanted,)
            got = values.get(s_name, {}).get(k_name, object())
            if any(got == w for w in wanted_set):
                context = f" when {key} = {format_value(got)}"
                values[section.name] = self._validate_section(section, {}, errors, context)

        # Keep declaration order for the output regardless of deferral.
        values = {s.name: values[s.name] for s in self.sections if s.name in values}

        view = Values(values)
        for section in self.sections:
            if section.name not in values:
                continue
            for check in section.checks:
                try:
                    errors.extend(check(view))
                except _Unavailable:
                    pass
        if errors:
            raise ConfigError(errors, source)
        return values

    @staticmethod
    def _validate_section(section: Section, raw: Mapping, errors: list,
                          required_context: str) -> dict[str, Any]:
        out: dict[str, Any] = {}
        prefix = section.name + "."
        known = [p.name for p in section.params]
        for key in raw:
            if key not in known:
                errors.append((prefix + str(key), _unknown("key", str(key), known)))

        for param in section.primary_params:
            group = section.group(param.name)
            given = [name for name in group if name in raw]
            if len(given) > 1:
                errors.append((prefix + param.name, "give only one of "
                               + ", ".join(prefix + g for g in given)))
                continue
            if not given:
                if param.required:
                    hint = ""
                    if len(group) > 1:
                        hint = " (give one of " + ", ".join(
                            f"{prefix}{g} [{section.param(g).unit}]" for g in group) + ")"
                    errors.append((prefix + param.name, f"required{required_context}{hint}"))
                else:
                    out[param.name] = param.default
                continue
            used = section.param(given[0])
            value, problems = used.validate(raw[used.name])
            for suffix, reason in problems:
                errors.append((prefix + used.name + suffix, reason))
            if problems:
                continue
            if used is not param:
                # Convert to the primary unit and hold it to the primary's bounds too.
                value, problems = param.validate(value / used.per_primary)
                for suffix, reason in problems:
                    errors.append((prefix + param.name + suffix,
                                   f"{reason} (converted from {prefix}{used.name})"))
                if problems:
                    continue
            out[param.name] = value
        return out
