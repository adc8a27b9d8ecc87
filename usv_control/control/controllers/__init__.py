"""Tracking controllers and their configuration from flat (ROS-style dotted) parameters.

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
from usv_control.control.controllers.terminal_smc import Afntsmc, AfntsmcGains, Nftsmc, NftsmcGains
from usv_control.control.rbf import RbfConfig
from usv_control.params import ParamError, ParamSpec, build, specs_of
from usv_sim.parameters import PARAMETER_SETS, VESSEL_FILE_SUFFIXES, parameter_set

__all__ = [
    "CONTROLLER_NAMES", "AdaptSignal", "Afntsmc", "AfntsmcGains", "CommonOptions",
    "Compensation", "ControllerConfig", "ControllerState", "Ftfosmc", "FtfosmcGains",
    "FtfosmcOptions", "Nftsmc", "NftsmcGains", "ReachingExponents", "Reading",
    "TrackingController", "controller_config", "controller_param_specs", "make_controller",
]

CONTROLLER_NAMES = ("rbf_ftfosmc", "ftfosmc", "afntsmc", "nftsmc")

# dotted prefix -> dataclass holding those parameters
_SECTIONS: dict[str, type] = {
    "": CommonOptions,
    "ftfosmc.": FtfosmcGains,
    "ftfosmc_options.": FtfosmcOptions,
    "afntsmc.": AfntsmcGains,
    "nftsmc.": NftsmcGains,
    "rbf.": RbfConfig,
}


@dataclass(frozen=True)
class ControllerConfig:
    """Everything needed to build any of the controllers.

    Attributes:
        kind: One of :data:`CONTROLLER_NAMES`.
        nominal_model: Parameter set the controller believes in (``B_completed`` or ``A``).
        common: Compensation and saturation.
        ftfosmc: FTFOSMC gains.
        ftfosmc_options: FTFOSMC readings and numerical options.
        afntsmc: AFNTSMC gains.
        nftsmc: NFTSMC gains.
        rbf: RBF network settings.
    """

    kind: str = "rbf_ftfosmc"
    nominal_model: str = "B_completed"
    common: CommonOptions = field(default_factory=CommonOptions)
    ftfosmc: FtfosmcGains = field(default_factory=FtfosmcGains)
    ftfosmc_options: FtfosmcOptions = field(default_factory=FtfosmcOptions)
    afntsmc: AfntsmcGains = field(default_factory=AfntsmcGains)
    nftsmc: NftsmcGains = field(default_factory=NftsmcGains)
    rbf: RbfConfig = field(default_factory=RbfConfig)


def controller_param_specs() -> list[ParamSpec]:
    """Declarations of every controller parameter (dotted names, as in the YAML files)."""
    specs = [
        ParamSpec("controller", "rbf_ftfosmc", "control law", choices=CONTROLLER_NAMES),
        ParamSpec("nominal_model", "B_completed", "vessel parameter set the controller uses",
                  choices=tuple(PARAMETER_SETS),
                      file_suffixes=VESSEL_FILE_SUFFIXES),
    ]
    for prefix, cls in _SECTIONS.items():
        specs.extend(specs_of(cls, prefix))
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
    kind = known["controller"].validate(values.get("controller", "rbf_ftfosmc"), where)
    nominal = known["nominal_model"].validate(values.get("nominal_model", "B_completed"),
                                              where)
    sections = {}
    for prefix, cls in _SECTIONS.items():
        names = {s.name for s in specs_of(cls, prefix)}
        sub = {k[len(prefix):]: v for k, v in values.items() if k in names}
        sections[prefix.rstrip(".") or "common"] = build(cls, sub, prefix, where)
    return ControllerConfig(kind=kind, nominal_model=nominal, **sections)


def make_controller(config: ControllerConfig, dt: float, batch: int | None = None,
                    exact: bool = True) -> TrackingController:
    """Instantiate the configured controller for control period ``dt`` [s].

    Args:
        config: Law, gains and options.
        dt: Control period [s].
        batch: ``None`` for one vessel (``(3,)`` vectors, as the node uses it) or the number
            ``N`` of vessels the controller steps at once (``(N, 3)`` vectors).
        exact: For a batch: bit for bit the numbers of single runs (default), or faster
            with last-bit differences (see :class:`TrackingController`).
    """
    model = parameter_set(config.nominal_model)
    common = config.common
    if config.kind == "rbf_ftfosmc":
        common = dataclasses.replace(common, compensation=Compensation.RBF)
    if config.kind in ("rbf_ftfosmc", "ftfosmc"):
        return Ftfosmc(dt, config.ftfosmc, config.ftfosmc_options, common, model, config.rbf,
                       batch, exact)
    if config.kind == "afntsmc":
        return Afntsmc(dt, config.afntsmc, common, model, config.rbf, batch, exact)
    if config.kind == "nftsmc":
        return Nftsmc(dt, config.nftsmc, common, model, config.rbf, batch, exact)
    raise ParamError(f"controller: unknown law {config.kind!r}; valid: "
                     + ", ".join(CONTROLLER_NAMES))
