"""Typed, ranged scenario fields: the checks every scenario value goes through before C++ sees it.

A field knows its type, default, allowed range and unit, and turns a raw value (from TOML, a dict
or a CLI flag) into a clean Python value or raises :class:`~dcmpc.errors.ScenarioError` with a
one-line message naming the key, the allowed range and the unit, e.g.
``gait.step_duration: must be in [0.2, 5] s, got -1.0``. NaN and inf never pass, nothing is clamped.
"""
from __future__ import annotations

import difflib
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Optional, Tuple

from .errors import ScenarioError


def type_name(value: Any) -> str:
    """TOML-style name of a value's type, for error messages."""
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, numbers.Integral):
        return "integer"
    if isinstance(value, numbers.Real):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, Mapping):
        return "table"
    if isinstance(value, (list, tuple)) or hasattr(value, "__array__"):
        return "array"
    return type(value).__name__


def show(value: Any) -> str:
    """Short rendering of a user value in an error message (never more than about 60 characters)."""
    if isinstance(value, str):
        return repr(value) if len(value) <= 40 else repr(value[:37] + "...")
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        digits = str(abs(int(value))) if abs(int(value)) < 10**4000 else None
        if digits is not None and len(digits) <= 20:
            return str(int(value))
        sign = "-" if value < 0 else ""
        if digits is None:
            return f"{sign}an integer of over 4000 digits"
        return f"{sign}{digits[0]}.{digits[1:4]}e{len(digits) - 1}"
    if isinstance(value, numbers.Real):
        return repr(real(value))
    if isinstance(value, (list, tuple)):
        text = "[" + ", ".join(show(v) for v in value[:8]) + (", ...]" if len(value) > 8 else "]")
        return text if len(text) <= 60 else text[:57] + "..."
    text = str(value)
    return text if len(text) <= 40 else text[:37] + "..."


def real(value: Any) -> float:
    """``float(value)`` for a real number, without OverflowError: an integer too large for a float
    becomes +-inf (which every range check then rejects with the field's range)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def unit_vector(value: Tuple[float, float], key: str) -> Tuple[float, float]:
    """``value / |value|``, scaled first so that neither the norm nor the quotient over- or underflows
    (``[1.7e308, 1.7e308]`` and ``[5e-324, 5e-324]`` both give ``[0.7071, 0.7071]``); a zero or
    non-finite vector raises ScenarioError naming ``key``."""
    dx, dy = value
    scale = max(abs(dx), abs(dy))
    if not (math.isfinite(scale) and scale > 0.0):
        raise ScenarioError(key, "must be a nonzero, finite vector [dx, dy] (it is normalised), "
                            f"got {show(list(value))}")
    dx, dy = dx / scale, dy / scale  # the larger component is now +-1: no overflow, no underflow
    norm = math.hypot(dx, dy)
    return dx / norm, dy / norm


def got(value: Any) -> str:
    """``"string 'abc'"``, ``"integer 5"``: a wrongly typed value in an error message."""
    return f"{type_name(value)} {show(value)}"


def fmt_number(v: float) -> str:
    """Compact number for ranges: 0.2, 5, 1e5, -1.5708."""
    if math.isfinite(v) and v == int(v) and abs(v) >= 1e4:
        mantissa, exponent = f"{v:e}".split("e")
        return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
    return f"{v:g}"


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and type(value).__name__ != "bool_"


def unknown_key_error(key: str, name: str, valid: Iterable[str], what: str = "key") -> ScenarioError:
    """Error for an unknown key, suggesting the closest valid one (difflib)."""
    valid = list(valid)
    close = difflib.get_close_matches(name, valid, n=1, cutoff=0.6)
    if close:
        hint = f"did you mean '{close[0]}'?"
    else:
        hint = "valid: " + (", ".join(valid) if valid else "none")
    return ScenarioError(key, f"unknown {what}; {hint}")


@dataclass(frozen=True)
class Field:
    """Base class. ``parse`` returns the clean value or raises ScenarioError(key, ...)."""

    default: Any
    doc: str = ""
    unit: str = ""

    def parse(self, value: Any, key: str) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def describe(self) -> str:
        """Allowed values, e.g. ``"[0.2, 5] s"`` (used in messages and CLI help)."""
        raise NotImplementedError  # pragma: no cover

    def to_plain(self, value: Any) -> Any:
        """The value as TOML/JSON-friendly data (lists instead of tuples)."""
        return value


@dataclass(frozen=True)
class Float(Field):
    """A real number in [lo, hi] (ends open with lo_open/hi_open); ``special`` values are also allowed."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    special: Tuple[float, ...] = ()
    special_doc: str = ""

    def interval(self, lo: Optional[float] = None, hi: Optional[float] = None) -> str:
        lo = self.lo if lo is None else lo
        hi = self.hi if hi is None else hi
        return f"{'(' if self.lo_open else '['}{fmt_number(lo)}, {fmt_number(hi)}{')' if self.hi_open else ']'}"

    def describe(self, lo: Optional[float] = None, hi: Optional[float] = None) -> str:
        text = self.interval(lo, hi) + (f" {self.unit}" if self.unit else "")
        if self.special:
            names = " or ".join(fmt_number(s) for s in self.special)
            text = f"{names}{f' ({self.special_doc})' if self.special_doc else ''} or in {text}"
        return text

    def parse(self, value: Any, key: str, lo: Optional[float] = None, hi: Optional[float] = None) -> float:
        lo = self.lo if lo is None else lo
        hi = self.hi if hi is None else hi
        if not _is_number(value):
            raise ScenarioError(key, f"must be a number in {self.describe(lo, hi)}, got {got(value)}")
        v = real(value)
        if v in self.special:
            return v
        ok = math.isfinite(v) and (v > lo if self.lo_open else v >= lo) and (v < hi if self.hi_open else v <= hi)
        if not ok:
            shown = show(value) if isinstance(value, numbers.Integral) and not math.isfinite(v) else show(v)
            raise ScenarioError(key, f"must be {'' if self.special else 'in '}{self.describe(lo, hi)}, got {shown}")
        return v


@dataclass(frozen=True)
class Int(Field):
    """An integer in [lo, hi] (floats such as 8.0 are rejected: counts are written as integers)."""

    lo: int = -(2**31)
    hi: int = 2**31 - 1

    def describe(self, lo: Optional[int] = None, hi: Optional[int] = None) -> str:
        lo = self.lo if lo is None else lo
        hi = self.hi if hi is None else hi
        return f"[{lo}, {hi}]" + (f" {self.unit}" if self.unit else "")

    def parse(self, value: Any, key: str, lo: Optional[int] = None, hi: Optional[int] = None) -> int:
        lo = self.lo if lo is None else lo
        hi = self.hi if hi is None else hi
        if not (isinstance(value, numbers.Integral) and _is_number(value)):
            raise ScenarioError(key, f"must be an integer in {self.describe(lo, hi)}, got {got(value)}")
        v = int(value)
        if not lo <= v <= hi:
            raise ScenarioError(key, f"must be in {self.describe(lo, hi)}, got {show(v)}")
        return v


@dataclass(frozen=True)
class Bool(Field):
    """true or false (TOML booleans only; 0/1 and strings are rejected)."""

    def describe(self) -> str:
        return "true or false"

    def parse(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise ScenarioError(key, f"must be true or false, got {got(value)}")
        return value


@dataclass(frozen=True)
class Choice(Field):
    """One string out of a fixed set; a near miss gets a suggestion."""

    choices: Tuple[str, ...] = ()

    def describe(self) -> str:
        return "one of " + ", ".join(f'"{c}"' for c in self.choices)

    def parse(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise ScenarioError(key, f"must be {self.describe()}, got {got(value)}")
        if value not in self.choices:
            close = difflib.get_close_matches(value, self.choices, n=1, cutoff=0.6)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise ScenarioError(key, f"must be {self.describe()}, got {show(value)}{hint}")
        return value


@dataclass(frozen=True)
class ChoiceSet(Field):
    """An array of distinct strings out of a fixed set (e.g. strategies to disable)."""

    choices: Tuple[str, ...] = ()

    def describe(self) -> str:
        return "an array of distinct values from " + ", ".join(f'"{c}"' for c in self.choices)

    def parse(self, value: Any, key: str) -> Tuple[str, ...]:
        if isinstance(value, str) or not isinstance(value, (list, tuple)):
            raise ScenarioError(key, f"must be {self.describe()}, got {got(value)}")
        seen = []
        for i, item in enumerate(value):
            Choice(default=None, choices=self.choices).parse(item, f"{key}[{i}]")
            if item in seen:
                raise ScenarioError(key, f"must not repeat values, got {show(item)} twice")
            seen.append(item)
        return tuple(seen)

    def to_plain(self, value: Any) -> Any:
        return list(value)


@dataclass(frozen=True)
class Vec2(Field):
    """Two real numbers ``[x, y]``, each in [lo, hi] (per component, may differ; the lower end open
    with ``lo_open``), and |v| <= norm_max."""

    lo: Tuple[float, float] = (-math.inf, -math.inf)
    hi: Tuple[float, float] = (math.inf, math.inf)
    norm_max: float = math.inf
    names: Tuple[str, str] = ("x", "y")
    lo_open: bool = False
    #: smallest nonzero magnitude of a component (a physical resolution: 1e-300 m is 0 or a mistake)
    tiny: float = 0.0

    def _interval(self, i: int) -> str:
        return f"{'(' if self.lo_open else '['}{fmt_number(self.lo[i])}, {fmt_number(self.hi[i])}]"

    def _inside(self, v: float, i: int) -> bool:
        if 0.0 < abs(v) < self.tiny:
            return False
        return (v > self.lo[i] if self.lo_open else v >= self.lo[i]) and v <= self.hi[i]

    def describe(self) -> str:
        a, b = self.names
        unit = f" in {self.unit}" if self.unit else ""
        if self.lo[0] == self.lo[1] and self.hi[0] == self.hi[1]:
            bounded = math.isfinite(self.lo[0]) or math.isfinite(self.hi[0])
            limits = f"each in {self._interval(0)}" if bounded else "each finite"
        else:
            limits = f"{a} in {self._interval(0)}, {b} in {self._interval(1)}"
        if self.tiny > 0.0:
            limits += f", each 0 or of magnitude >= {fmt_number(self.tiny)}"
        if math.isfinite(self.norm_max):
            limits += f", magnitude <= {fmt_number(self.norm_max)}{' ' + self.unit if self.unit else ''}"
        return f"[{a}, {b}]{unit}, {limits}"

    def parse(self, value: Any, key: str) -> Tuple[float, float]:
        if hasattr(value, "tolist") and not isinstance(value, (list, tuple)):
            value = value.tolist()
        if isinstance(value, str) or not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ScenarioError(key, f"must be an array of 2 numbers {self.describe()}, got {got(value)}")
        out = []
        for i, item in enumerate(value):
            if not _is_number(item) or not math.isfinite(real(item)) or not self._inside(real(item), i):
                raise ScenarioError(key, f"must be {self.describe()}, got {show(list(value))}")
            out.append(real(item))
        if math.hypot(*out) > self.norm_max:
            raise ScenarioError(key, f"must be {self.describe()}, got magnitude {fmt_number(math.hypot(*out))}")
        return (out[0], out[1])

    def to_plain(self, value: Any) -> Any:
        return list(value)


@dataclass(frozen=True)
class Text(Field):
    """A non-empty string (e.g. a file path; its meaning is checked by the caller)."""

    def describe(self) -> str:
        return "a non-empty string"

    def parse(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise ScenarioError(key, f"must be {self.describe()}, got {got(value)}")
        return value


@dataclass(frozen=True)
class Table:
    """A named group of fields (one TOML table), with optional sub-tables (e.g. robot.torso)."""

    name: str
    fields: Mapping[str, Field]
    subtables: Mapping[str, "Table"] = field(default_factory=dict)
    doc: str = ""

    def parse(self, raw: Any, prefix: Optional[str] = None, bounds: Optional[Mapping[str, Mapping[str, Any]]] = None
              ) -> dict:
        """Validate a raw mapping and fill in defaults (fields whose default is None stay absent).

        ``bounds`` narrows numeric ranges that depend on other tables, e.g.
        ``{"step": {"hi": number_of_steps}}`` (keyword arguments of the field's ``parse``).
        """
        bounds = bounds or {}
        prefix = prefix or self.name
        if raw is None:
            raw = {}
        if not isinstance(raw, Mapping):
            raise ScenarioError(prefix, f"must be a table, got {got(raw)}")
        valid = list(self.fields) + list(self.subtables)
        for k in raw:
            if k not in valid:
                raise unknown_key_error(f"{prefix}.{k}", str(k), valid)
        out: dict = {}
        for k, f in self.fields.items():
            if k in raw:
                out[k] = f.parse(raw[k], f"{prefix}.{k}", **bounds.get(k, {}))
            elif f.default is not None:
                out[k] = f.default
        for k, sub in self.subtables.items():
            out[k] = sub.parse(raw.get(k), f"{prefix}.{k}")
        return out

    def to_plain(self, values: Mapping[str, Any]) -> dict:
        out = {}
        for k, f in self.fields.items():
            if k in values and values[k] is not None:
                out[k] = f.to_plain(values[k])
        for k, sub in self.subtables.items():
            out[k] = sub.to_plain(values[k])
        return out

    def lookup(self, dotted: str) -> Optional[Field]:
        """Field for a key relative to this table (``"torso.accel_max"``), or None."""
        head, _, rest = dotted.partition(".")
        if rest:
            sub = self.subtables.get(head)
            return sub.lookup(rest) if sub else None
        return self.fields.get(head)


@dataclass(frozen=True)
class Vec3(Field):
    """Three real numbers, component i in [lo[i], hi[i]]."""

    lo: Tuple[float, float, float] = (-math.inf, -math.inf, -math.inf)
    hi: Tuple[float, float, float] = (math.inf, math.inf, math.inf)
    names: Tuple[str, str, str] = ("x", "y", "z")

    def describe(self) -> str:
        parts = ", ".join(f"{n} in [{fmt_number(a)}, {fmt_number(b)}]" for n, a, b in zip(self.names, self.lo, self.hi))
        return f"[{', '.join(self.names)}]{' in ' + self.unit if self.unit else ''}, {parts}"

    def parse(self, value: Any, key: str) -> Tuple[float, float, float]:
        if hasattr(value, "tolist") and not isinstance(value, (list, tuple)):
            value = value.tolist()
        if isinstance(value, str) or not isinstance(value, (list, tuple)) or len(value) != 3:
            raise ScenarioError(key, f"must be an array of 3 numbers {self.describe()}, got {got(value)}")
        out = []
        for i, item in enumerate(value):
            if not _is_number(item) or not math.isfinite(real(item)) or not self.lo[i] <= real(item) <= self.hi[i]:
                raise ScenarioError(key, f"must be {self.describe()}, got {show(list(value))}")
            out.append(real(item))
        return (out[0], out[1], out[2])

    def to_plain(self, value: Any) -> Any:
        return list(value)


@dataclass(frozen=True)
class TableList(Field):
    """An array of tables (TOML ``[[name]]``), each parsed by ``table``; at most ``max_items``.
    Errors name the item (``gait.steps[3].duration``)."""

    table: Any = None  # Table
    min_items: int = 1
    max_items: int = 10000

    def describe(self) -> str:
        return f"an array of {self.min_items} to {self.max_items} tables"

    def parse(self, value: Any, key: str) -> Tuple[dict, ...]:
        if isinstance(value, (str, Mapping)) or not isinstance(value, (list, tuple)):
            raise ScenarioError(key, f"must be {self.describe()}, got {got(value)}")
        if not self.min_items <= len(value) <= self.max_items:
            raise ScenarioError(key, f"must be {self.describe()}, got {len(value)} items")
        return tuple(self.table.parse(item, f"{key}[{i}]") for i, item in enumerate(value))

    def to_plain(self, value: Any) -> Any:
        return [self.table.to_plain(v) for v in value]
