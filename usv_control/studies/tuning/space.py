"""The search space of a tune, derived from the laws' own parameter declarations.

Each searched parameter is a controller parameter (dotted name, as in the YAML files, e.g.
``ftfosmc.alpha_r``) whose declaration (:func:`usv_control.params.param`: type, valid range)
gives its kind and its outer bounds. Its search range is, unless the tune section gives one
(``ranges.<name>: [low, high]``), the declared range narrowed to ``[v / 100, 100 v]`` around the
file's value ``v``; a float range is searched on a log scale when it is positive and spans at
least a decade. Booleans and enumerations are categorical.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from usv_control.control.controllers import ControllerConfig, controller_param_specs
from usv_control.control.controllers.registry import law
from usv_control.params import ParamError, ParamSpec

__all__ = ["DEFAULT_PARAMETERS", "Dimension", "config_value", "default_parameters",
           "search_space", "values_of"]

#: Factor around the file's value of a default range.
SPAN = 100.0

#: The parameters searched when the tune section lists none: the surface and reaching gains
#: of each law, and what adapts (the RBF gain and leakage, AFNTSMC's adaptive gain law).
DEFAULT_PARAMETERS: dict[str, tuple[str, ...]] = {
    "rbf_ftfosmc": ("ftfosmc.alpha_s", "ftfosmc.beta_s", "ftfosmc.alpha_r", "ftfosmc.beta_r",
                    "rbf.gain", "rbf.leakage"),
    "ftfosmc": ("ftfosmc.alpha_s", "ftfosmc.beta_s", "ftfosmc.alpha_r", "ftfosmc.beta_r"),
    "afntsmc": ("afntsmc.alpha_s", "afntsmc.beta_s", "afntsmc.alpha_r", "afntsmc.beta_r",
                "afntsmc.gamma_k", "afntsmc.k_max", "afntsmc.boundary_layer"),
    "nftsmc": ("nftsmc.alpha_s", "nftsmc.beta_s", "nftsmc.alpha_r", "nftsmc.beta_r",
               "nftsmc.D", "nftsmc.h"),
}


def _sections(kind: str) -> tuple[str, ...]:
    """Sections of the parameters ``kind`` reads (the common options are read by every law)."""
    return (*law(kind).sections, "rbf")


@dataclass(frozen=True)
class Dimension:
    """One searched parameter.

    Attributes:
        name: Dotted controller parameter name.
        kind: ``float``, ``int`` or ``categorical``.
        low, high: Search bounds (numbers), inclusive.
        log: Searched on a log scale.
        choices: Values of a categorical dimension.
        initial: The file's value (the first trial).
    """

    name: str
    kind: str
    low: float = math.nan
    high: float = math.nan
    log: bool = False
    choices: tuple[Any, ...] = ()
    initial: Any = None

    def clipped(self, value: Any) -> Any:
        """``value`` within the search range (categorical values as they are)."""
        if self.kind == "categorical":
            return value
        out = min(max(float(value), self.low), self.high)
        return int(out) if self.kind == "int" else out

    def describe(self) -> str:
        """``name in [low, high] (log)`` or ``name in {a, b}``."""
        if self.kind == "categorical":
            return f"{self.name} in {{{', '.join(map(str, self.choices))}}}"
        return f"{self.name} in [{self.low:.4g}, {self.high:.4g}]" + (" (log)" if self.log
                                                                       else "")


def default_parameters(kind: str) -> tuple[str, ...]:
    """The searched parameters of ``kind`` when the tune section lists none."""
    return DEFAULT_PARAMETERS[kind]


def config_value(config: ControllerConfig, name: str) -> Any:
    """The value of dotted parameter ``name`` in ``config`` (enums as their string)."""
    section, _, field = name.rpartition(".")
    holder = getattr(config, section) if section else config.common
    value = getattr(holder, field)
    return value.value if hasattr(value, "value") and not isinstance(value, (int, float)) \
        else value


def search_space(kind: str, base: ControllerConfig, names: Sequence[str],
                 ranges: Mapping[str, Any], where: str = "") -> tuple[Dimension, ...]:
    """The dimensions of ``names`` for law ``kind`` around the values of ``base``.

    Raises:
        ParamError: A name that is no parameter of the law, listed twice, not searchable
            (a vector), or a range outside its declaration.
    """
    specs = {s.name: s for s in controller_param_specs()}
    allowed = _sections(kind)
    if len(set(names)) != len(names):
        raise ParamError(f"{where}parameters: a name is listed twice")
    unknown = sorted(set(ranges) - set(names))
    if unknown:
        raise ParamError(f"{where}ranges.{unknown[0]}: not among usv_tune.parameters")
    out = []
    for name in names:
        spec = specs.get(name) if isinstance(name, str) else None
        section = name.rpartition(".")[0] if isinstance(name, str) else ""
        if spec is None or name in ("controller", "nominal_model") or \
                (section and section not in allowed):
            raise ParamError(f"{where}parameters: {name!r} is no parameter of {kind} (valid: "
                             "the dotted names of its usv_controller section, e.g. "
                             f"{DEFAULT_PARAMETERS[kind][0]})")
        out.append(_dimension(spec, config_value(base, name), ranges.get(name),
                              f"{where}ranges.{name}"))
    return tuple(out)


def _dimension(spec: ParamSpec, value: Any, given: Any, where: str) -> Dimension:
    if spec.choices is not None or spec.kind is bool:
        choices = tuple(spec.choices) if spec.choices is not None else (False, True)
        if given is not None:
            raise ParamError(f"{where}: a categorical parameter takes no range")
        return Dimension(spec.name, "categorical", choices=choices, initial=value)
    if spec.kind not in (float, int):
        raise ParamError(f"{where}: {spec.name} ({spec.range_text()}) cannot be searched")
    if given is not None:
        if isinstance(given, str) or not isinstance(given, Sequence) or len(given) != 2:
            raise ParamError(f"{where}: expected [low, high]")
        low, high = (float(given[0]), float(given[1]))
        if not low < high:
            raise ParamError(f"{where}: expected low < high, got [{low:g}, {high:g}]")
        for bound in (low, high):
            spec.validate(int(bound) if spec.kind is int else bound, where[:-len(spec.name)])
    else:
        v = float(value)
        if not v > 0.0:
            raise ParamError(f"{where}: give a range (the file's value is {v:g}, so none can "
                             "be derived from it)")
        low, high = v / SPAN, v * SPAN
        if spec.low is not None:
            low = max(low, spec.low)
        if spec.high is not None:
            high = min(high, spec.high)
        if spec.open_low and spec.low is not None and low <= spec.low:
            low = math.nextafter(spec.low, math.inf) if spec.low != 0.0 else high / SPAN**2
    log = low > 0.0 and high / low >= 10.0
    if spec.kind is int:
        return Dimension(spec.name, "int", math.ceil(low), math.floor(high), log, (), value)
    return Dimension(spec.name, "float", low, high, log, (), value)


def values_of(trial_params: Mapping[str, Any], space: Sequence[Dimension]) -> dict[str, Any]:
    """The controller overrides of a trial: its parameters, typed as their declarations."""
    out = {}
    for dim in space:
        value = trial_params[dim.name]
        out[dim.name] = float(value) if dim.kind == "float" else (
            int(value) if dim.kind == "int" else value)
    return out
