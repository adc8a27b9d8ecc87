"""Vessel models: the coefficient dataclass, CyberShip II's documented sets, files, the lookup.

:class:`CyberShip2Params` holds the rigid-body and hydrodynamic coefficients of a generic
3-DOF Fossen model (SI units, Fossen notation): rigid-body and added mass with a centre of
gravity offset, linear, quadratic and cubic surge damping, and the cross-coupled sway-yaw terms
CyberShip II has; it builds the constant inertia matrix ``M = M_RB + M_A``. Two sets are
documented with their sources: :data:`SET_B_COMPLETED` (the default plant) and :data:`SET_A`.
Any other vessel is a YAML file (:func:`load_vessel_file`, :func:`write_vessel_file`: a
``vessel:`` mapping of these field names, the terms not given zero), checked by
:func:`physical_problems`. :func:`parameter_set` takes a preset name or a file path. The model
that uses them is :class:`usv_sim.cybership2.CyberShip2`. Numpy and PyYAML.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

__all__ = [
    "PARAMETER_SETS",
    "SET_A",
    "SET_B_COMPLETED",
    "VESSEL_FILE_SUFFIXES",
    "CyberShip2Params",
    "VesselModelError",
    "is_vessel_file",
    "load_vessel_file",
    "parameter_set",
    "physical_problems",
    "write_vessel_file",
]

#: A ``parameter_set`` / ``nominal_model`` value ending so names a vessel file, not a preset.
VESSEL_FILE_SUFFIXES = (".yaml", ".yml")


class VesselModelError(ValueError):
    """A vessel file is missing, malformed, or its model is not physical (the reason says)."""


@dataclass(frozen=True)
class CyberShip2Params:
    """Rigid-body and hydrodynamic coefficients of CyberShip II (SI units).

    Naming: ``X_uu`` is ``X_{|u|u}``, ``Y_vv`` is ``Y_{|v|v}``, ``Y_rv`` is ``Y_{|r|v}``,
    ``Y_vr`` is ``Y_{|v|r}``, ``Y_rr`` is ``Y_{|r|r}``, and likewise for ``N_*``. The dotted
    derivatives (``X_udot`` ...) are added-mass terms. Signs follow Fossen: the hydrodynamic
    derivatives of a stable hull are mostly negative, and ``D`` is built from their negatives.

    Attributes:
        name: Label of the set.
        m: Mass [kg].
        Iz: Yaw moment of inertia about the body origin [kg m^2].
        xg: Longitudinal position of the centre of gravity, forward of the origin [m].
        X_udot: Surge added mass [kg].
        Y_vdot: Sway added mass [kg].
        Y_rdot: Sway-yaw added mass [kg m].
        N_vdot: Yaw-sway added mass [kg m].
        N_rdot: Yaw added inertia [kg m^2].
        X_u: Linear surge damping [kg/s].
        X_uu: Quadratic surge damping ``X_{|u|u}`` [kg/m].
        X_uuu: Cubic surge damping [kg s/m^2].
        Y_v: Linear sway damping [kg/s].
        Y_vv: ``Y_{|v|v}`` [kg/m].
        Y_rv: ``Y_{|r|v}`` [kg].
        Y_r: Linear sway-yaw damping [kg m/s].
        Y_vr: ``Y_{|v|r}`` [kg].
        Y_rr: ``Y_{|r|r}`` [kg m].
        N_v: Linear yaw-sway damping [kg m/s].
        N_vv: ``N_{|v|v}`` [kg].
        N_rv: ``N_{|r|v}`` [kg m].
        N_r: Linear yaw damping [kg m^2/s].
        N_vr: ``N_{|v|r}`` [kg m].
        N_rr: ``N_{|r|r}`` [kg m^2].
    """

    name: str
    m: float
    Iz: float
    xg: float
    X_udot: float
    Y_vdot: float
    Y_rdot: float
    N_vdot: float
    N_rdot: float
    X_u: float
    X_uu: float
    X_uuu: float
    Y_v: float
    Y_vv: float
    Y_rv: float
    Y_r: float
    Y_vr: float
    Y_rr: float
    N_v: float
    N_vv: float
    N_rv: float
    N_r: float
    N_vr: float
    N_rr: float

    def mass_matrix(self) -> np.ndarray:
        """Return the constant inertia matrix ``M = M_RB + M_A``.

        Returns:
            (3, 3) array ``[[m - X_udot, 0, 0], [0, m - Y_vdot, m xg - Y_rdot],
            [0, m xg - N_vdot, Iz - N_rdot]]`` in body-frame units (kg, kg m, kg m^2).
        """
        m, xg = self.m, self.xg
        return np.array(
            [
                [m - self.X_udot, 0.0, 0.0],
                [0.0, m - self.Y_vdot, m * xg - self.Y_rdot],
                [0.0, m * xg - self.N_vdot, self.Iz - self.N_rdot],
            ]
        )


# Set B-completed (docs/paper.md#parameter-sets): the paper's Table 2 (Skjetne, Fossen &
# Kokotovic 2005) with
# xg = 0.046 instead of the typo 0.460, completed by the Set A values of the seven coefficients
# Table 2 omits (Y_rv, Y_vr, Y_rr, N_r, N_vr, N_rv, N_rr).
SET_B_COMPLETED = CyberShip2Params(
    name="B_completed",
    m=23.8,
    Iz=1.76,
    xg=0.046,
    X_udot=-2.0,
    Y_vdot=-10.0,
    Y_rdot=0.0,
    N_vdot=0.0,
    N_rdot=-1.0,
    X_u=-0.7225,
    X_uu=-1.3274,
    X_uuu=-5.8664,
    Y_v=-0.8612,
    Y_vv=-36.2823,
    Y_rv=-0.805,
    Y_r=0.1079,
    Y_vr=-0.845,
    Y_rr=-3.45,
    N_v=0.1052,
    N_vv=5.0437,
    N_rv=0.13,
    N_r=-1.9,
    N_vr=0.08,
    N_rr=-0.75,
)

# Set A (docs/paper.md#parameter-sets): Skjetne, Smogeli & Fossen (2004), MIC 25(1):3-27.
SET_A = CyberShip2Params(
    name="A",
    m=23.8,
    Iz=1.76,
    xg=0.046,
    X_udot=-2.0,
    Y_vdot=-10.0,
    Y_rdot=0.0,
    N_vdot=0.0,
    N_rdot=-1.0,
    X_u=-0.72253,
    X_uu=-1.32742,
    X_uuu=-5.86643,
    Y_v=-0.88965,
    Y_vv=-36.47287,
    Y_rv=-0.805,
    Y_r=-7.250,
    Y_vr=-0.845,
    Y_rr=-3.450,
    N_v=0.03130,
    N_vv=3.95645,
    N_rv=0.130,
    N_r=-1.900,
    N_vr=0.080,
    N_rr=-0.750,
)

PARAMETER_SETS: dict[str, CyberShip2Params] = {
    "B_completed": SET_B_COMPLETED,
    "A": SET_A,
}


def is_vessel_file(name: str) -> bool:
    """Whether a model name is a vessel file path (by its suffix) rather than a preset."""
    return isinstance(name, str) and name.lower().endswith(VESSEL_FILE_SUFFIXES)


def parameter_set(name: str) -> CyberShip2Params:
    """Look up a vessel model: a preset by name, or a vessel file by path.

    Args:
        name: ``"B_completed"`` (default plant), ``"A"``, or the path of a vessel YAML file
            (``*.yaml`` / ``*.yml``, relative to the working directory).

    Returns:
        The frozen parameter set.

    Raises:
        ValueError: If ``name`` is not a known set; the message lists the valid names.
        VesselModelError: (a ValueError) for a file that is missing, malformed or not
            physical.
    """
    if is_vessel_file(name):
        path = Path(name).expanduser().resolve()
        try:
            stamp = os.stat(path).st_mtime_ns
        except OSError:
            raise VesselModelError(f"vessel file not found: {name}") from None
        return _cached_file(str(path), stamp)
    try:
        return PARAMETER_SETS[name]
    except (KeyError, TypeError):
        valid = ", ".join(repr(k) for k in PARAMETER_SETS)
        raise ValueError(f"unknown vessel model {name!r}; valid: {valid} or a vessel file "
                         "(*.yaml)") from None


@lru_cache(maxsize=32)
def _cached_file(path: str, mtime_ns: int) -> CyberShip2Params:
    return load_vessel_file(path)


_FIELDS = tuple(f.name for f in dataclasses.fields(CyberShip2Params))
_REQUIRED = ("m", "Iz")
#: Largest speeds [m/s, m/s, rad/s] over which single-axis damping must dissipate.
_CHECK_SPEEDS = (5.0, 2.0, 2.0)


def physical_problems(p: CyberShip2Params) -> list[str]:
    """Why ``p`` is not a physical vessel model (empty: it is).

    Refused: a non-finite coefficient; ``m <= 0`` or ``Iz <= 0``; a mass matrix
    ``M = M_RB + M_A`` that is not symmetric (``Y_rdot != N_vdot``) or not positive definite
    (the kinetic energy would be indefinite); and negative damping along any single axis: a hull
    moving in pure surge, pure sway or pure yaw must lose energy at every speed up to
    5 m/s, 2 m/s, 2 rad/s (``d11(u) >= 0``, ``d22(v) >= 0``, ``d33(r) >= 0``). The cross-coupled
    sway-yaw terms are not required to dissipate on their own: CyberShip II's Set A, identified
    from the model ship, has a linear damping matrix with an indefinite symmetric part.
    """
    out: list[str] = []
    bad = [name for name in _FIELDS[1:] if not math.isfinite(getattr(p, name))]
    if bad:
        return [f"non-finite coefficient(s): {', '.join(bad)}"]
    if p.m <= 0.0:
        out.append(f"mass m = {p.m:g} kg is not positive")
    if p.Iz <= 0.0:
        out.append(f"yaw inertia Iz = {p.Iz:g} kg m^2 is not positive")
    M = p.mass_matrix()
    if not np.allclose(M, M.T, rtol=1e-12, atol=1e-12):
        out.append(f"mass matrix not symmetric: m23 = {M[1, 2]:.6g} != m32 = {M[2, 1]:.6g} "
                   "(need Y_rdot == N_vdot)")
    else:
        eig = np.linalg.eigvalsh(M)
        if eig[0] <= 0.0:
            out.append("mass matrix M = M_RB + M_A not positive definite (eigenvalues "
                       f"{np.array2string(eig, precision=4)}): check m, Iz, xg and the added "
                       "masses (X_udot, Y_vdot, N_rdot are <= 0 for a real hull)")
    u_max, v_max, r_max = _CHECK_SPEEDS
    for axis, unit, speed, terms, values in (
            ("surge", "m/s", u_max, ("X_u", "X_uu", "X_uuu"),
             (-p.X_u, -p.X_uu * u_max, -p.X_uuu * u_max * u_max)),
            ("sway", "m/s", v_max, ("Y_v", "Y_vv"), (-p.Y_v, -p.Y_vv * v_max)),
            ("yaw", "rad/s", r_max, ("N_r", "N_rr"), (-p.N_r, -p.N_rr * r_max))):
        # d(s) = c0 + c1 s + c2 s^2 on [0, speed]: non-negative iff it is at both ends and at
        # an interior minimum
        c0, c1, c2 = (list(values) + [0.0])[:3]
        c1, c2 = c1 / speed, c2 / (speed * speed)
        points = [0.0, speed] + ([-c1 / (2.0 * c2)] if c2 > 0.0 and 0.0 < -c1 / (2.0 * c2)
                                 < speed else [])
        worst = min(points, key=lambda s: c0 + c1 * s + c2 * s * s)
        if c0 + c1 * worst + c2 * worst * worst < -1e-12:
            out.append(f"negative {axis} damping at {worst:.3g} {unit} ({', '.join(terms)} "
                       "must make the hull lose energy; derivatives of a stable hull are <= 0)")
    return out


def load_vessel_file(path: str | Path) -> CyberShip2Params:
    """Read a vessel model from YAML: a ``vessel:`` mapping of :class:`CyberShip2Params` fields.

    ``m`` and ``Iz`` are required, ``name`` defaults to the file's stem, every other
    coefficient to 0 (a term the hull does not have).

    Raises:
        VesselModelError: a missing file, malformed YAML (with its line), no ``vessel:``
            mapping, an unknown or non-numeric key, a missing ``m`` / ``Iz``, or a model that
            is not physical (:func:`physical_problems`, every reason).
    """
    import yaml

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise VesselModelError(f"vessel file not found: {path} ({exc.strerror})") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise VesselModelError(f"{path}: malformed YAML{where}") from None
    section = doc.get("vessel") if isinstance(doc, dict) else None
    if not isinstance(section, dict):
        raise VesselModelError(f"{path}: needs a top-level 'vessel:' mapping of coefficients")
    unknown = sorted(set(section) - set(_FIELDS))
    if unknown:
        raise VesselModelError(f"{path}: vessel.{unknown[0]}: unknown coefficient; valid: "
                               + ", ".join(_FIELDS))
    missing = [k for k in _REQUIRED if k not in section]
    if missing:
        raise VesselModelError(f"{path}: vessel.{missing[0]} is required")
    values: dict = {"name": str(section.get("name", path.stem))}
    for key in _FIELDS[1:]:
        value = section.get(key, 0.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise VesselModelError(f"{path}: vessel.{key}: {value!r} is not a number")
        values[key] = float(value)
    params = CyberShip2Params(**values)
    problems = physical_problems(params)
    if problems:
        raise VesselModelError(f"{path}: not a physical vessel model: " + "; ".join(problems))
    return params


def write_vessel_file(params: CyberShip2Params, path: str | Path, header: str = "") -> Path:
    """Write ``params`` as a vessel YAML file :func:`load_vessel_file` reads back exactly.

    ``header`` (lines without ``#``) goes first as comments. Floats are written with ``repr``,
    so the file holds the same doubles.
    """
    path = Path(path)
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines.append("vessel:")
    lines.append(f"  name: {params.name}")
    lines += [f"  {key}: {float(getattr(params, key))!r}" for key in _FIELDS[1:]]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path
