"""CyberShip II parameter sets: the coefficient dataclass, the documented sets and the lookup.

:class:`CyberShip2Params` holds the rigid-body and hydrodynamic coefficients (SI units, Fossen
notation) and builds the constant inertia matrix ``M = M_RB + M_A``. Two sets are documented
with their sources: :data:`SET_B_COMPLETED` (the default plant) and :data:`SET_A`;
:func:`parameter_set` looks one up by name in :data:`PARAMETER_SETS`. The model that uses them
is :class:`usv_sim.cybership2.CyberShip2`. Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "PARAMETER_SETS",
    "SET_A",
    "SET_B_COMPLETED",
    "CyberShip2Params",
    "parameter_set",
]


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


def parameter_set(name: str) -> CyberShip2Params:
    """Look up a named parameter set.

    Args:
        name: ``"B_completed"`` (default plant) or ``"A"``.

    Returns:
        The frozen parameter set.

    Raises:
        ValueError: If ``name`` is not a known set; the message lists the valid names.
    """
    try:
        return PARAMETER_SETS[name]
    except (KeyError, TypeError):
        valid = ", ".join(repr(k) for k in PARAMETER_SETS)
        raise ValueError(f"unknown CyberShip II parameter set {name!r}; valid: {valid}") from None
