"""QoS of the recorder and of rosbag2 bags: subscription matching and the metadata YAML form.

ROS-free (no ``rclpy``): everything works on rosbags :class:`~rosbags.interfaces.Qos` tuples.
:func:`choose_subscription_qos` and :func:`incompatible_offers` decide what the ``usv_recorder``
node subscribes with; :func:`qos_to_yaml` and :func:`qos_from_yaml` convert the
``offered_qos_profiles`` text of MCAP channel metadata and ``metadata.yaml`` (rosbag2 metadata
version 9, or 8 when reading).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

__all__ = [
    "SubscriptionQos",
    "choose_subscription_qos",
    "incompatible_offers",
    "publisher_offer",
    "qos_from_yaml",
    "qos_to_yaml",
]

#: ``rmw`` "infinite" duration (``RMW_DURATION_INFINITE``) as rosbag2 writes it.
_INFINITE = QosTime(9223372036, 854775807)


def publisher_offer(reliable: bool = True, latched: bool = False, depth: int = 0) -> Qos:
    """The profile a publisher with these policies offers (rmw's infinite times elsewhere).

    Args:
        reliable: Reliable (else best effort).
        latched: Transient local (else volatile).
        depth: Keep-last depth; 0 for an unknown history (as some offers report it).
    """
    return Qos(
        history=QosHistory.KEEP_LAST if depth else QosHistory.UNKNOWN,
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    )


@dataclass(frozen=True)
class SubscriptionQos:
    """QoS a recorder subscription requests (keep-last history).

    Attributes:
        reliability: ``RELIABLE`` or ``BEST_EFFORT``.
        durability: ``TRANSIENT_LOCAL`` or ``VOLATILE``.
        depth: Keep-last depth of the subscription's queue.
        notes: Human-readable remarks on mixed offers (empty when the offers agree).
    """

    reliability: QosReliability
    durability: QosDurability
    depth: int
    notes: tuple[str, ...] = ()


def choose_subscription_qos(offers: Sequence[Qos], depth: int = 1000) -> SubscriptionQos:
    """Choose the subscription QoS that matches every offering publisher.

    The rule is rosbag2's (``Rosbag2QoS::adapt_request_to_offers``): reliable only if every
    publisher is reliable (a reliable request does not match a best-effort offer), transient
    local only if every publisher is transient local (a transient-local request does not match
    a volatile offer). The depth is at least ``depth`` and at least the deepest offer, so the
    recorder's queue absorbs bursts.

    Args:
        offers: QoS profiles of the publishers on the topic.
        depth: Minimum keep-last depth.

    Returns:
        The QoS to request. With no offers: reliable, volatile.
    """
    if depth < 1:
        raise ValueError(f"depth must be >= 1, got {depth}")
    notes: list[str] = []
    n_reliable = sum(q.reliability == QosReliability.RELIABLE for q in offers)
    n_latched = sum(q.durability == QosDurability.TRANSIENT_LOCAL for q in offers)
    if n_reliable == len(offers):
        reliability = QosReliability.RELIABLE
    else:
        reliability = QosReliability.BEST_EFFORT
        if n_reliable:
            notes.append(
                f"{n_reliable} of {len(offers)} publishers are reliable: subscribing best "
                "effort, messages of the reliable ones may be dropped"
            )
    if offers and n_latched == len(offers):
        durability = QosDurability.TRANSIENT_LOCAL
    else:
        durability = QosDurability.VOLATILE
        if n_latched:
            notes.append(
                f"{n_latched} of {len(offers)} publishers are transient local: subscribing "
                "volatile, messages published before the recorder joined are not recorded"
            )
    deepest = max((q.depth for q in offers if q.history == QosHistory.KEEP_LAST), default=0)
    return SubscriptionQos(reliability, durability, max(depth, deepest), tuple(notes))


def incompatible_offers(current: SubscriptionQos, offers: Sequence[Qos]) -> list[Qos]:
    """List the offers that an existing subscription does not match.

    Args:
        current: QoS of the existing subscription.
        offers: QoS profiles of the publishers now on the topic.

    Returns:
        The offers that cannot reach the subscription (reliable request vs. a non-reliable
        offer, transient-local request vs. a non-transient-local offer).
    """
    bad = []
    for q in offers:
        if (
            current.reliability == QosReliability.RELIABLE
            and q.reliability != QosReliability.RELIABLE
        ) or (
            current.durability == QosDurability.TRANSIENT_LOCAL
            and q.durability != QosDurability.TRANSIENT_LOCAL
        ):
            bad.append(q)
    return bad


def _time_dict(t: QosTime) -> dict[str, int]:
    return {"sec": int(t.sec), "nsec": int(t.nsec)}


def qos_to_yaml(profiles: Sequence[Qos]) -> str:
    """Serialise QoS profiles the way rosbag2 Jazzy does (metadata version 9).

    A YAML sequence of mappings with lower-case policy names (``keep_last``, ``reliable``,
    ``transient_local``, ``automatic``) and durations as ``{sec, nsec}``; the string stored in
    the MCAP channel metadata ``offered_qos_profiles`` and (as a list) in ``metadata.yaml``.

    Args:
        profiles: QoS profiles.

    Returns:
        The YAML text (empty string for no profiles, as rosbag2 writes it).
    """
    if not profiles:
        return ""
    items = [
        {
            "history": q.history.name.lower(),
            "depth": int(q.depth),
            "reliability": q.reliability.name.lower(),
            "durability": q.durability.name.lower(),
            "deadline": _time_dict(q.deadline),
            "lifespan": _time_dict(q.lifespan),
            "liveliness": q.liveliness.name.lower(),
            "liveliness_lease_duration": _time_dict(q.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions),
        }
        for q in profiles
    ]
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False)


def _policy(enum: Any, value: Any, default: Any) -> Any:
    if isinstance(value, int) and not isinstance(value, bool):
        try:
            return enum(value)
        except ValueError:
            return default
    if isinstance(value, str):
        return enum.__members__.get(value.upper(), default)
    return default


def _time(value: Any) -> QosTime:
    if isinstance(value, Mapping):
        return QosTime(int(value.get("sec", 0)), int(value.get("nsec", 0)))
    return QosTime(0, 0)


def qos_from_yaml(text: str) -> list[Qos]:
    """Parse ``offered_qos_profiles`` YAML of rosbag2 metadata version 9 (names) or 8 (ints).

    Args:
        text: The YAML text (may be empty).

    Returns:
        The profiles; unknown policy values become ``UNKNOWN``.

    Raises:
        ValueError: The text is not a YAML sequence of mappings.
    """
    if not text or not text.strip():
        return []
    items = yaml.safe_load(text)
    if items is None:
        return []
    if not isinstance(items, list) or not all(isinstance(x, Mapping) for x in items):
        raise ValueError("offered_qos_profiles must be a YAML sequence of mappings")
    return [
        Qos(
            history=_policy(QosHistory, x.get("history"), QosHistory.UNKNOWN),
            depth=int(x.get("depth", 0)),
            reliability=_policy(QosReliability, x.get("reliability"), QosReliability.UNKNOWN),
            durability=_policy(QosDurability, x.get("durability"), QosDurability.UNKNOWN),
            deadline=_time(x.get("deadline")),
            lifespan=_time(x.get("lifespan")),
            liveliness=_policy(QosLiveliness, x.get("liveliness"), QosLiveliness.UNKNOWN),
            liveliness_lease_duration=_time(x.get("liveliness_lease_duration")),
            avoid_ros_namespace_conventions=bool(x.get("avoid_ros_namespace_conventions", False)),
        )
        for x in items
    ]
