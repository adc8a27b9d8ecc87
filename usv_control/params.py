"""One declaration per parameter: default, description and valid range.

Gain and option dataclasses declare their fields with :func:`param`. The same declarations
serve the offline scenario loader (validation with one clear message per bad value) and the
ROS nodes (``ParameterDescriptor`` with description and range), so both worlds accept and
refuse exactly the same values.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["ParamError", "ParamSpec", "build", "flatten", "param", "specs_of", "take_prefix"]

T = TypeVar("T")


class ParamError(ValueError):
    """A parameter value is missing, of the wrong type or out of range."""


@dataclass(frozen=True)
class ParamSpec:
    """Declaration of one scalar or fixed-length parameter.

    Attributes:
        name: Dotted name, e.g. ``ftfosmc.alpha_s``.
        default: Default value (float, int, bool, str, or tuple of floats).
        description: One line, with units.
        low: Lowest valid value (numbers), or None.
        high: Highest valid value, or None.
        choices: Valid strings (enums), or None.
        file_suffixes: With ``choices``: a string ending in one of these (a file path) is
            valid too, e.g. a vessel file beside the named presets.
        length: Required length of a float tuple, or None (scalars, or any length).
        open_low: The low bound itself is invalid (``value > low``).
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None
    open_low: bool = False
    file_suffixes: tuple[str, ...] | None = None

    @property
    def kind(self) -> type:
        """Python type of the value: float, int, bool, str or tuple."""
        return tuple if isinstance(self.default, tuple) else type(self.default)

    def range_text(self) -> str:
        """Human-readable valid range."""
        if self.choices is not None:
            text = "one of " + ", ".join(self.choices)
            if self.file_suffixes:
                text += " or a file (" + ", ".join("*" + s for s in self.file_suffixes) + ")"
            return text
        if self.kind is bool:
            return "true or false"
        if self.kind is str:
            return "a non-empty string"
        def num(x: float) -> str:  # integers in full (a seed's 2147483647), floats short
            return str(int(x)) if self.kind is int and float(x).is_integer() else f"{x:g}"
        lo = "-inf" if self.low is None else num(self.low)
        hi = "inf" if self.high is None else num(self.high)
        bracket = "(" if self.open_low or self.low is None else "["
        text = f"{bracket}{lo}, {hi}]"
        if self.kind is tuple:
            count = "a list of floats" if self.length is None else f"{self.length} floats"
            text = f"{count}, each in {text}"
        return text

    def validate(self, value: Any, where: str = "") -> Any:
        """Return ``value`` converted to the declared type, or raise :class:`ParamError`."""
        label = f"{where}{self.name}"
        bad = f"{label}: invalid value {value!r}; expected {self.range_text()}"
        kind = self.kind
        if kind is bool:
            if not isinstance(value, bool):
                raise ParamError(bad)
            return value
        if kind is str:
            if not isinstance(value, str) or not value or \
                    (self.choices and value not in self.choices
                     and not value.lower().endswith(self.file_suffixes or ())):
                raise ParamError(bad)
            return value
        if kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParamError(bad + " (an integer)")
            self._check_range(value, bad)
            return value
        if kind is tuple:
            if isinstance(value, str) or not hasattr(value, "__len__") or \
                    (self.length is not None and len(value) != self.length):
                raise ParamError(bad)
            return tuple(self._number(v, bad) for v in value)
        return self._number(value, bad)

    def _number(self, value: Any, bad: str) -> float:
        if isinstance(value, int) and not isinstance(value, bool):
            # ROS 2 refuses an integer for a double parameter; refuse it here the same way
            raise ParamError(bad + f" (a float: write {value}.0)")
        if not isinstance(value, float):
            raise ParamError(bad)
        value = float(value)
        if not math.isfinite(value):
            raise ParamError(bad + " (finite)")
        self._check_range(value, bad)
        return value

    def _check_range(self, value: float, bad: str) -> None:
        if self.low is not None and (value < self.low or (self.open_low and value == self.low)):
            raise ParamError(bad)
        if self.high is not None and value > self.high:
            raise ParamError(bad)


def param(default: Any, description: str, low: float | None = None,
          high: float | None = None, *, open_low: bool = False,
          choices: tuple[str, ...] | None = None) -> Any:
    """Declare a dataclass field with its description and valid range (or string choices)."""
    meta = {"description": description, "low": low, "high": high, "open_low": open_low,
            "choices": choices}
    return dataclasses.field(default=default, metadata=meta)


def specs_of(cls: type, prefix: str = "") -> list[ParamSpec]:
    """Parameter declarations of a dataclass declared with :func:`param`."""
    out = []
    for f in dataclasses.fields(cls):
        if "description" not in f.metadata:
            continue
        default = f.default
        choices = f.metadata.get("choices")
        length = None
        if isinstance(default, enum.Enum):
            choices = tuple(str(m.value) for m in type(default))
            default = str(default.value)
        elif isinstance(default, tuple):
            length = len(default) or None  # an empty default: any length
        out.append(ParamSpec(name=prefix + f.name, default=default,
                             description=f.metadata["description"], low=f.metadata["low"],
                             high=f.metadata["high"], choices=choices, length=length,
                             open_low=f.metadata["open_low"]))
    return out


def build(cls: type[T], values: Mapping[str, Any] | None = None, prefix: str = "",
          where: str = "") -> T:
    """Instantiate ``cls`` from ``values`` (keys without ``prefix``), validating each one.

    Unknown keys are refused, so a misspelt gain never silently falls back to its default.
    """
    values = dict(values or {})
    specs = {s.name[len(prefix):]: s for s in specs_of(cls, prefix)}
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise ParamError(f"{where}{prefix}{unknown[0]}: unknown parameter; valid: "
                         + ", ".join(sorted(specs)))
    kwargs = {}
    enum_types = {f.name: type(f.default) for f in dataclasses.fields(cls)
                  if isinstance(f.default, enum.Enum)}
    for key, spec in specs.items():
        if key not in values:
            continue
        value = spec.validate(values[key], where)
        if key in enum_types:
            value = enum_types[key](value)
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except ValueError as exc:  # cross-field checks in __post_init__
        raise ParamError(f"{where}{prefix.rstrip('.')}: {exc}") from exc


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested mappings to dotted keys, as ROS 2 does for parameter files."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def take_prefix(values: dict[str, Any], prefix: str) -> dict[str, Any]:
    """Remove the dotted keys under ``prefix.`` from ``values``; return them without it."""
    keys = [k for k in values if k.startswith(prefix + ".")]
    return {k[len(prefix) + 1:]: values.pop(k) for k in keys}
