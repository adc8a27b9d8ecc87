"""Tracking controllers and their configuration from flat (ROS-style dotted) parameters.

The laws are the table :data:`~usv_control.control.controllers.registry.LAWS`; names,
parameter sections, :class:`ControllerConfig` and :func:`make_controller` are derived from it.
``rbf_ftfosmc`` (default) is FTFOSMC with the RBF estimate; ``ftfosmc``, ``afntsmc`` and
``nftsmc`` take the ``compensation`` parameter (default ``none``), so each can be run with
or without an estimator for ablations.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from usv_control.control.controllers.base import (
    CommonOptions,
    Compensation,
    ControllerState,
    TrackingController,
)
from usv_control.control.controllers.ftfosmc import (
    AdaptSignal,
    Ftfosmc,
    FtfosmcGains,
    FtfosmcOptions,
    ReachingExponents,
    Reading,
)
from usv_control.control.controllers.registry import (
    CONTROLLER_NAMES,
    LAWS,
    SHARED_SECTIONS,
    Law,
    law,
    section_types,
)
from usv_control.control.controllers.terminal_smc import Afntsmc, AfntsmcGains, Nftsmc, NftsmcGains
from usv_control.control.rbf import RbfConfig
from usv_control.params import ParamError, ParamSpec, build, specs_of
from usv_sim.parameters import PARAMETER_SETS, VESSEL_FILE_SUFFIXES, parameter_set

__all__ = [
    "CONTROLLER_NAMES", "LAWS", "AdaptSignal", "Afntsmc", "AfntsmcGains", "CommonOptions",
    "Compensation", "ControllerConfig", "ControllerState", "Ftfosmc", "FtfosmcGains",
    "FtfosmcOptions", "Law", "Nftsmc", "NftsmcGains", "ReachingExponents", "Reading",
    "TrackingController", "controller_config", "controller_param_specs", "make_controller",
]


def _law_sections() -> tuple[tuple[str, Any], ...]:
    """Each law's own sections at their defaults, in registry order."""
    return tuple((prefix, cls()) for prefix, cls in section_types().items()
                 if prefix not in SHARED_SECTIONS)


@dataclass(frozen=True)
class ControllerConfig:
    """Everything needed to build any of the registered laws.

    The sections of the laws (``ftfosmc``, ``ftfosmc_options``, ``afntsmc``, ``nftsmc``, and
    those of a law registered later) are read as attributes: ``config.ftfosmc``.

    Attributes:
        kind: A name of :data:`CONTROLLER_NAMES`.
        nominal_model: Parameter set the controller believes in (``B_completed`` or ``A``).
        common: Compensation, saturation, anti-windup (every law).
        rbf: RBF network settings (every law).
        sections: ``(prefix, dataclass value)`` of each law's own parameter section.
    """

    kind: str = "rbf_ftfosmc"
    nominal_model: str = "B_completed"
    common: CommonOptions = field(default_factory=CommonOptions)
    rbf: RbfConfig = field(default_factory=RbfConfig)
    sections: tuple[tuple[str, Any], ...] = field(default_factory=_law_sections)

    def __getattr__(self, name: str) -> Any:  # only for names that are no field
        try:
            sections = object.__getattribute__(self, "sections")
        except AttributeError:  # not built yet (unpickling)
            raise AttributeError(name) from None
        for prefix, value in sections:
            if prefix == name:
                return value
        raise AttributeError(f"{type(self).__name__} has no section {name!r}")

    def with_section(self, prefix: str, value: Any) -> ControllerConfig:
        """A copy with section ``prefix`` replaced by ``value`` (``common`` and ``rbf`` too)."""
        if prefix in ("common", "rbf"):
            return dataclasses.replace(self, **{prefix: value})
        if prefix not in dict(self.sections):
            raise KeyError(f"no controller section {prefix!r}")
        return dataclasses.replace(self, sections=tuple(
            (p, value if p == prefix else v) for p, v in self.sections))


def controller_param_specs() -> list[ParamSpec]:
    """Declarations of every controller parameter (dotted names, as in the YAML files)."""
    specs = [
        ParamSpec("controller", next(iter(LAWS)), "control law", choices=tuple(LAWS)),
        ParamSpec("nominal_model", "B_completed", "vessel parameter set the controller uses",
                  choices=tuple(PARAMETER_SETS),
                  file_suffixes=VESSEL_FILE_SUFFIXES),
    ]
    for prefix, cls in section_types().items():
        specs.extend(specs_of(cls, f"{prefix}." if prefix else ""))
    return specs


def controller_config(values: Mapping[str, Any] | None = None, where: str = "",
                      ignore_unknown: bool = False) -> ControllerConfig:
    """Build a :class:`ControllerConfig` from dotted parameters, validating every value.

    Args:
        values: e.g. ``{"controller": "afntsmc", "afntsmc.gamma_k": 2.0}``.
        where: Prefix for error messages (a file or node name).
        ignore_unknown: Skip keys that are not controller parameters (a node also holds
            others such as ``rate_hz``); otherwise refuse them.
    """
    values = dict(values or {})
    known = {s.name: s for s in controller_param_specs()}
    unknown = sorted(set(values) - set(known))
    if unknown and not ignore_unknown:
        raise ParamError(f"{where}{unknown[0]}: unknown controller parameter")
    kind = known["controller"].validate(values.get("controller", next(iter(LAWS))), where)
    nominal = known["nominal_model"].validate(values.get("nominal_model", "B_completed"),
                                              where)
    built: dict[str, Any] = {}
    for prefix, cls in section_types().items():
        dotted = f"{prefix}." if prefix else ""
        names = {s.name for s in specs_of(cls, dotted)}
        sub = {k[len(dotted):]: v for k, v in values.items() if k in names}
        built[prefix] = build(cls, sub, dotted, where)
    return ControllerConfig(kind=kind, nominal_model=nominal, common=built.pop(""),
                            rbf=built.pop("rbf"), sections=tuple(built.items()))


def make_controller(config: ControllerConfig, dt: float, batch: int | None = None,
                    exact: bool = True) -> TrackingController:
    """Instantiate the configured law for control period ``dt`` [s].

    Args:
        config: Law, gains and options.
        dt: Control period [s].
        batch: ``None`` for one vessel (``(3,)`` vectors, as the node uses it) or the number
            ``N`` of vessels the controller steps at once (``(N, 3)`` vectors).
        exact: For a batch: bit for bit the numbers of single runs (default), or faster
            with last-bit differences (see :class:`TrackingController`).

    Raises:
        ParamError: ``config.kind`` is no registered law.
    """
    try:
        entry = law(config.kind)
    except KeyError as exc:
        raise ParamError(f"controller: {exc.args[0]}") from None
    if entry.compensation is not None:
        config = dataclasses.replace(config, common=dataclasses.replace(
            config.common, compensation=entry.compensation))
    return entry.cls.from_config(config, dt, parameter_set(config.nominal_model), batch, exact)
