"""The one table of control laws: name -> (class, the parameter sections it reads).

Names (:data:`CONTROLLER_NAMES`), the YAML/ROS parameter sections, the configuration
(:class:`~usv_control.control.controllers.ControllerConfig`) and the factory
(:func:`~usv_control.control.controllers.make_controller`) are all derived from :data:`LAWS`.
Every law is built the same way, ``cls.from_config(config, dt, model, batch, exact)``, so a new
law is one module (its gains dataclass and its :class:`TrackingController` subclass with that
classmethod) plus one line here (docs/architecture.md#add-a-controller).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

from usv_control.control.controllers.base import CommonOptions, Compensation, TrackingController
from usv_control.control.controllers.ftfosmc import Ftfosmc, FtfosmcGains, FtfosmcOptions
from usv_control.control.controllers.terminal_smc import Afntsmc, AfntsmcGains, Nftsmc, NftsmcGains
from usv_control.control.rbf import RbfConfig

__all__ = ["CONTROLLER_NAMES", "LAWS", "SHARED_SECTIONS", "Law", "law", "section_types"]


@dataclass(frozen=True)
class Law:
    """One control law of the registry.

    Attributes:
        cls: The law; built as ``cls.from_config(config, dt, model, batch, exact)``.
        sections: Its own parameter sections, ``{prefix: dataclass}`` (``"ftfosmc"`` is read
            from the dotted parameters ``ftfosmc.*``); the shared ones
            (:data:`SHARED_SECTIONS`) are read by every law.
        compensation: A compensation the law always uses (``rbf_ftfosmc``: the RBF
            estimate), or None to take the ``compensation`` parameter.
    """

    cls: type[TrackingController]
    sections: Mapping[str, type] = field(default_factory=dict)
    compensation: Compensation | None = None


#: Sections every law reads: the common options (no prefix) and the RBF estimator.
SHARED_SECTIONS: Mapping[str, type] = MappingProxyType({"": CommonOptions, "rbf": RbfConfig})

#: The laws, in the order they are listed (the first is the default).
LAWS: dict[str, Law] = {
    "rbf_ftfosmc": Law(Ftfosmc, {"ftfosmc": FtfosmcGains, "ftfosmc_options": FtfosmcOptions},
                       Compensation.RBF),
    "ftfosmc": Law(Ftfosmc, {"ftfosmc": FtfosmcGains, "ftfosmc_options": FtfosmcOptions}),
    "afntsmc": Law(Afntsmc, {"afntsmc": AfntsmcGains}),
    "nftsmc": Law(Nftsmc, {"nftsmc": NftsmcGains}),
}


class _Names(Sequence[str]):
    """The names of :data:`LAWS`, read at each use (a law registered later is in it)."""

    def __getitem__(self, index):  # type: ignore[override]
        return tuple(LAWS)[index]

    def __len__(self) -> int:
        return len(LAWS)

    def __iter__(self) -> Iterator[str]:
        return iter(tuple(LAWS))

    def __contains__(self, name: object) -> bool:
        return name in LAWS

    def __repr__(self) -> str:
        return repr(tuple(LAWS))


#: Names of the laws (a live view of :data:`LAWS`).
CONTROLLER_NAMES: Sequence[str] = _Names()


def law(name: str) -> Law:
    """The registry entry of ``name``.

    Raises:
        KeyError: No such law (the message lists the valid ones).
    """
    try:
        return LAWS[name]
    except KeyError:
        raise KeyError(f"unknown law {name!r}; valid: {', '.join(LAWS)}") from None


def section_types() -> dict[str, type]:
    """Every parameter section, ``{prefix: dataclass}``, in declaration order.

    The common options, each law's own sections in registry order, then the RBF estimator's.

    Raises:
        ValueError: Two laws declare one prefix with different dataclasses, or a law one of
            the shared prefixes.
    """
    out: dict[str, type] = {"": SHARED_SECTIONS[""]}
    for name, entry in LAWS.items():
        for prefix, cls in entry.sections.items():
            if prefix in SHARED_SECTIONS or out.setdefault(prefix, cls) is not cls:
                raise ValueError(f"law {name}: section {prefix!r} is already "
                                 f"{(SHARED_SECTIONS.get(prefix) or out[prefix]).__name__}")
    out["rbf"] = SHARED_SECTIONS["rbf"]
    return out
