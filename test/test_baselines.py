"""The baselines AFNTSMC and NFTSMC: hand-computed commands and closed-loop regressions.

The expected commands are computed here with plain numpy, independently of
``usv_control.control.controllers.terminal_smc`` / ``base`` / ``smc``, from the documented
standard forms (module docstring of ``terminal_smc`` and ``docs/paper.md#baselines``):

* surface ``s = e_dot + alpha_s sig^p(e) + beta_s phi_q(e)`` with the C^1 patch
  ``phi_q(e) = kappa e + g e|e|`` for ``|e| <= eps``, ``kappa = (2 - q) eps^(q-1)``,
  ``g = (q - 1) eps^(q-2)``, and ``sig^q(e)`` outside;
* ``a_cmd = x_r_ddot - (alpha_s p |e|^(p-1) + beta_s phi_q'(e)) e_dot
  - alpha_r sig^n1(s) - beta_r sig^n2(s) - K sat(s / width)``;
* NFTSMC: ``K = D``, ``width = h``; AFNTSMC: ``K = k_hat`` with the explicit-Euler update
  ``k_hat <- clip(k_hat + dt (gamma_k |s| - sigma_k k_hat), 0, k_max)`` from ``k_hat = 0``,
  the command of step ``k`` using the gain before that step's update;
* plant inversion ``tau = M R(psi)^T (a_cmd - S(r) R(psi) nu)``, world NED / body FRD.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from paper_config import paper_common

from usv_control.analysis.metrics import compute_metrics
from usv_control.apps.experiment import plan_runs, reference_for, simulate
from usv_control.config.scenario import load_scenario
from usv_control.control.controllers import (
    Afntsmc,
    AfntsmcGains,
    Nftsmc,
    NftsmcGains,
    make_controller,
)

PAPER = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "paper.yaml"

# Inertia of the default plant ("B_completed", docs/paper.md#parameter-sets), written out from
# its coefficients:
# m = 23.8 kg, Iz = 1.76 kg m^2, xg = 0.046 m, X_udot = -2, Y_vdot = -10, Y_rdot = N_vdot = 0,
# N_rdot = -1: M = [[m - X_udot, 0, 0], [0, m - Y_vdot, m xg - Y_rdot],
# [0, m xg - N_vdot, Iz - N_rdot]].
M_PLANT = np.array([[25.8, 0.0, 0.0],
                    [0.0, 33.8, 23.8 * 0.046],
                    [0.0, 23.8 * 0.046, 2.76]])


# ---------------------------------------------------------------- independent oracle
def rot(psi):
    return np.array([[math.cos(psi), -math.sin(psi), 0.0],
                     [math.sin(psi), math.cos(psi), 0.0],
                     [0.0, 0.0, 1.0]])


def skew(r):
    return np.array([[0.0, -r, 0.0], [r, 0.0, 0.0], [0.0, 0.0, 0.0]])


def spow(x, p):
    """sig^p(x) = |x|^p sign(x)."""
    return np.array([math.copysign(abs(v) ** p, v) if v != 0.0 else 0.0 for v in x])


def patch(e, q, eps):
    """phi_q(e) and its derivative, element by element."""
    kappa = (2.0 - q) * eps ** (q - 1.0)
    g = (q - 1.0) * eps ** (q - 2.0)
    val, der = [], []
    for v in e:
        if abs(v) <= eps:
            val.append(kappa * v + g * v * abs(v))
            der.append(kappa + 2.0 * g * abs(v))
        else:
            val.append(math.copysign(abs(v) ** q, v))
            der.append(q * abs(v) ** (q - 1.0))
    return np.array(val), np.array(der)


def test_oracle_patch_is_c1_at_eps():
    # the oracle's own patch joins sig^q with matching value and slope (else it proves nothing)
    for q, eps in ((5 / 9, 0.1), (3 / 5, 0.15)):
        inside = patch(np.array([eps]), q, eps)
        outside = patch(np.array([eps * (1 + 1e-12)]), q, eps)
        assert inside[0] == pytest.approx(outside[0], rel=1e-9)
        assert inside[1] == pytest.approx(outside[1], rel=1e-9)


def errors(eta, nu, x_r, x_r_dot):
    e = np.array(eta, dtype=float) - x_r
    e[2] = (e[2] + math.pi) % (2.0 * math.pi) - math.pi
    return e, rot(eta[2]) @ nu - x_r_dot


def surface(e, e_dot, law):
    phi, _ = patch(e, law["q"], law["eps"])
    return e_dot + law["alpha_s"] * spow(e, law["p"]) + law["beta_s"] * phi


def expected(eta, nu, x_r, x_r_dot, x_r_ddot, law, gain):
    """``(tau, s, a_cmd)`` of the documented law with switching gain ``gain`` (per axis)."""
    e, e_dot = errors(eta, nu, x_r, x_r_dot)
    _, dphi = patch(e, law["q"], law["eps"])
    s = surface(e, e_dot, law)
    slope = law["alpha_s"] * law["p"] * np.abs(e) ** (law["p"] - 1.0) + law["beta_s"] * dphi
    a = (x_r_ddot - slope * e_dot - law["alpha_r"] * spow(s, law["n1"])
         - law["beta_r"] * spow(s, law["n2"]) - gain * np.clip(s / law["width"], -1.0, 1.0))
    R = rot(eta[2])
    tau = M_PLANT @ R.T @ (a - skew(nu[2]) @ R @ nu)
    return tau, s, a


def reference_with_surface(eta, nu, x_r, s_target, law):
    """``x_r_dot`` that puts the surface at ``s_target`` (to place axes inside/outside sat)."""
    e, _ = errors(eta, nu, x_r, np.zeros(3))
    phi, _ = patch(e, law["q"], law["eps"])
    x2 = rot(eta[2]) @ nu
    return x2 + law["alpha_s"] * spow(e, law["p"]) + law["beta_s"] * phi - s_target


# Table 3 numbers, as the paper scenario configures both baselines
TABLE3 = {"alpha_s": 0.2, "beta_s": 0.2, "p": 5 / 3, "q": 5 / 9, "eps": 0.1,
          "alpha_r": 2.3, "beta_r": 2.3, "n1": 5 / 3, "n2": 7 / 9}
# Distinct values for every gain and exponent: Table 3 has alpha_s = beta_s,
# alpha_r = beta_r and the same 5/3 in surface and reaching, so a swap would go unseen there.
DISTINCT = {"alpha_s": 0.3, "beta_s": 0.7, "p": 7 / 5, "q": 3 / 5, "eps": 0.15,
            "alpha_r": 1.9, "beta_r": 3.1, "n1": 9 / 5, "n2": 2 / 3}

# e = eta - x_r = [0.05 (inside the patch), -0.22 (sig^q), -0.2832 (heading, wrapped from
# 6 - 2 pi)]; psi near pi and r != 0 so that R, R^T and S(r) all matter.
ETA1 = np.array([0.45, -0.40, 3.0])
NU1 = np.array([0.15, -0.04, 0.12])
XR1 = np.array([0.40, -0.18, -3.0])
XRDD1 = np.array([-0.02, 0.01, 0.003])
# e = [1.6 (|e| > 1: still sig^q, no switching exponent in the baselines), -0.6, 0.02]
ETA2 = np.array([2.1, -0.5, -0.7])
NU2 = np.array([-0.08, 0.06, -0.3])
XR2 = np.array([0.5, 0.1, -0.72])
XRDD2 = np.array([0.01, -0.03, 0.02])


def test_hand_computation_of_one_simple_state():
    # psi = 0, nu = 0, e = [0.5, 0, 0], x_r_dot = x_r_ddot = 0: tau_X = 25.8 a_x with
    # s = 0.2 * 0.5^(5/3) + 0.2 * 0.5^(5/9) = 0.199075,
    # a_x = -2.3 s^(5/3) - 2.3 s^(7/9) = -0.811526 (calculator), tau_X = -20.9374 N;
    # NFTSMC adds -D sat(s/h) = -0.2: tau_X = 25.8 * (-1.011526) = -26.0974 N.
    zero = np.zeros(3)
    xr = np.array([-0.5, 0.0, 0.0])
    afn = Afntsmc(1e-3, common=paper_common()).step(0.0, zero, zero, xr, zero, zero)
    nft = Nftsmc(1e-3, common=paper_common()).step(0.0, zero, zero, xr, zero, zero)
    assert afn == pytest.approx([-20.9374, 0.0, 0.0], abs=1e-4)
    assert nft == pytest.approx([-26.0974, 0.0, 0.0], abs=1e-4)


def scenario_controller(kind, dt=1e-3):
    return make_controller(load_scenario(PAPER).controller(kind), dt)


@pytest.mark.parametrize("eta, nu, xr, xrdd, s_target", [
    (ETA1, NU1, XR1, XRDD1, np.array([0.04, -0.3, 0.7])),
    (ETA2, NU2, XR2, XRDD2, np.array([-0.06, 1.4, -0.02])),
])
def test_nftsmc_command_equals_hand_computation(eta, nu, xr, xrdd, s_target):
    # |s| < h = 0.1 on one or two axes (linear part of sat), |s| > h on the others
    law = {**TABLE3, "width": 0.1}
    xrd = reference_with_surface(eta, nu, xr, s_target, law)
    c = scenario_controller("nftsmc")
    tau = c.step(0.0, eta.copy(), nu.copy(), xr, xrd, xrdd)
    tau_hand, s_hand, a_hand = expected(eta, nu, xr, xrd, xrdd, law, 0.2)
    assert s_hand == pytest.approx(s_target, abs=1e-12)
    assert c.state.surface == pytest.approx(s_hand, abs=1e-12)
    assert c.state.acceleration == pytest.approx(a_hand, rel=1e-12, abs=1e-12)
    assert tau == pytest.approx(tau_hand, rel=1e-12, abs=1e-12)
    # a second step at the other state: NFTSMC has no memory
    tau2 = c.step(1e-3, ETA2.copy(), NU2.copy(), XR2, np.zeros(3), XRDD2)
    assert tau2 == pytest.approx(expected(ETA2, NU2, XR2, np.zeros(3), XRDD2, law, 0.2)[0],
                                 rel=1e-12, abs=1e-12)


def test_nftsmc_distinct_gains_equal_hand_computation():
    g = NftsmcGains(alpha_s=0.3, beta_s=0.7, m1=7 / 5, m2=3 / 5, eps=0.15, h=0.25, D=0.9,
                    alpha_r=1.9, beta_r=3.1, n1=9 / 5, n2=2 / 3)
    law = {**DISTINCT, "width": 0.25}
    s_target = np.array([0.1, -0.4, 0.05])
    xrd = reference_with_surface(ETA1, NU1, XR1, s_target, law)
    c = Nftsmc(1e-3, g, paper_common())
    tau = c.step(0.0, ETA1.copy(), NU1.copy(), XR1, xrd, XRDD1)
    assert tau == pytest.approx(expected(ETA1, NU1, XR1, xrd, XRDD1, law, 0.9)[0],
                                rel=1e-12, abs=1e-12)


def test_afntsmc_scenario_gains_first_steps_equal_hand_computation():
    law = {**TABLE3, "width": 0.01}  # Phi = 0.01, gamma_k = 1, sigma_k = 0, k_max = 10
    dt = 1e-3
    c = scenario_controller("afntsmc", dt)
    xrd1 = reference_with_surface(ETA1, NU1, XR1, np.array([0.3, -0.5, 0.8]), law)
    tau1 = c.step(0.0, ETA1.copy(), NU1.copy(), XR1, xrd1, XRDD1)
    tau1_hand, s1, _ = expected(ETA1, NU1, XR1, xrd1, XRDD1, law, np.zeros(3))
    assert tau1 == pytest.approx(tau1_hand, rel=1e-12, abs=1e-12)  # k_hat(0) = 0
    assert c.k_hat == pytest.approx(dt * np.abs(s1), rel=1e-12)
    # one axis inside the boundary layer |s| < Phi
    xrd2 = reference_with_surface(ETA2, NU2, XR2, np.array([0.004, -0.2, 0.5]), law)
    tau2 = c.step(dt, ETA2.copy(), NU2.copy(), XR2, xrd2, XRDD2)
    tau2_hand, s2, _ = expected(ETA2, NU2, XR2, xrd2, XRDD2, law, dt * np.abs(s1))
    assert tau2 == pytest.approx(tau2_hand, rel=1e-12, abs=1e-12)
    assert c.k_hat == pytest.approx(dt * (np.abs(s1) + np.abs(s2)), rel=1e-12)


def test_afntsmc_adaptive_gain_leakage_and_bound_equal_hand_computation():
    # a fast adaptation (gamma_k dt = 2) so that k_hat weighs in the second command, with
    # leakage, distinct gains and exponents, and a bound that the third step reaches
    g = AfntsmcGains(alpha_s=0.3, beta_s=0.7, m1=7.0, n1=5.0, q1=3.0, p1=5.0, eps=0.15,
                     alpha_r=1.9, beta_r=3.1, m2=9.0, n2=5.0, q2=2.0, p2=3.0,
                     gamma_k=200.0, sigma_k=4.0, k_max=1.5, boundary_layer=0.05)
    law = {**DISTINCT, "width": 0.05}
    dt = 0.01
    c = Afntsmc(dt, g, paper_common())
    xrd1 = reference_with_surface(ETA1, NU1, XR1, np.array([0.3, -0.45, 0.02]), law)
    tau1 = c.step(0.0, ETA1.copy(), NU1.copy(), XR1, xrd1, XRDD1)
    tau1_hand, s1, _ = expected(ETA1, NU1, XR1, xrd1, XRDD1, law, np.zeros(3))
    assert tau1 == pytest.approx(tau1_hand, rel=1e-12, abs=1e-12)
    k1 = np.clip(dt * 200.0 * np.abs(s1), 0.0, 1.5)  # = [0.6, 0.9, 0.04]
    assert c.k_hat == pytest.approx(k1, rel=1e-12)
    xrd2 = reference_with_surface(ETA2, NU2, XR2, np.array([-0.03, 0.4, -0.6]), law)
    tau2 = c.step(dt, ETA2.copy(), NU2.copy(), XR2, xrd2, XRDD2)
    tau2_hand, s2, _ = expected(ETA2, NU2, XR2, xrd2, XRDD2, law, k1)
    assert tau2 == pytest.approx(tau2_hand, rel=1e-12, abs=1e-12)
    k2 = np.clip(k1 + dt * (200.0 * np.abs(s2) - 4.0 * k1), 0.0, 1.5)
    assert k2[0] < 1.5 and k2[1] == 1.5  # axis y hits the bound k_max
    assert c.k_hat == pytest.approx(k2, rel=1e-12)
    # the switching term alone: same state, gain k2 against gain 0
    tau3 = c.step(2 * dt, ETA2.copy(), NU2.copy(), XR2, xrd2, XRDD2)
    tau3_hand = expected(ETA2, NU2, XR2, xrd2, XRDD2, law, k2)[0]
    assert tau3 == pytest.approx(tau3_hand, rel=1e-12, abs=1e-12)
    assert np.abs(tau3 - expected(ETA2, NU2, XR2, xrd2, XRDD2, law, 0.0)[0]).max() > 10.0


# ---------------------------------------------------------------- closed loop, paper scenario
T_RUN = 8.0      # [s] position settles at ~3.7 s (0.01 m band); heading does not, see below
WINDOW = 3.0     # [s] RMSE window [5 s, 8 s]
# Regression values: measured with the code of commit 666dfc8 (the laws checked against the
# hand computations above), by this very computation (simulate + compute_metrics). The same
# code run over the full 63 s scenario reproduces the README: afntsmc settles at 25.695 s,
# steady RMSE 2.18e-3 m / 4.79e-3 rad; nftsmc never settles, 3.81e-3 m / 0.081 rad.
# A 1e-12 m change of the initial pose moves them by < 1e-11 (relative), so rel = 1e-6 only
# absorbs floating-point differences between platforms.
REGRESSION = {
    "afntsmc": {"rmse_position_m": 0.004245600577857409,
                "rmse_heading_rad": 0.08526528313232133,
                "iae_position": 0.22978692903646175,
                "max_abs_tau": [9.77467251441533, 9.480318720435589, 1.7425760051799657]},
    "nftsmc": {"rmse_position_m": 0.00462150890155237,
               "rmse_heading_rad": 0.16321376909568883,
               "iae_position": 0.2261776534148372,
               "max_abs_tau": [12.868611477504373, 13.53361860231193, 1.7279758749373515]},
}
# |tau| bounds with margin over the measured peaks (the initial transient, t < 1 s, for X and
# Y; the yaw moment holds the ~1.5-1.9 N m eq. 48 disturbance): [N, N, N m]
TAU_BOUND = {"afntsmc": [12.0, 12.0, 2.5], "nftsmc": [16.0, 16.0, 2.5]}


@pytest.fixture(scope="module")
def paper_runs():
    scenario = load_scenario(PAPER)
    reference = reference_for(scenario)
    period = 1.0 / scenario.controller_node.rate_hz
    runs = {r.name: r for r in plan_runs(scenario)}
    return {kind: simulate(runs[kind], reference, T_RUN, period, progress=None)
            for kind in ("afntsmc", "nftsmc")}


@pytest.mark.parametrize("kind", ["afntsmc", "nftsmc"])
def test_baseline_closed_loop_on_the_paper_scenario(paper_runs, kind):
    log = paper_runs[kind]
    assert log.meta["diverged_at_s"] is None
    t, e, tau = log.t, log.error, log.tau
    assert t[-1] == pytest.approx(T_RUN) and np.isfinite(tau).all()
    e_xy = np.hypot(e[:, 0], e[:, 1])
    assert e_xy[0] == pytest.approx(math.hypot(0.1, 0.1))  # x_r(0) = [0.1, 0.1, 0]
    # planar error down by more than 20x after 5 s (measured: 30x afntsmc, 27x nftsmc)
    assert e_xy[t >= 5.0].max() < e_xy[0] / 20.0
    assert (np.abs(tau).max(axis=0) <= TAU_BOUND[kind]).all()
    # after the transient the surge/sway forces are small: the reference moves at <= 0.2 m/s
    assert np.abs(tau[t >= 2.0, :2]).max() < 1.0
    metrics = compute_metrics(log, steady_window_s=WINDOW)
    for key, value in REGRESSION[kind].items():
        assert metrics[key] == pytest.approx(value, rel=1e-6), key
    assert metrics["settling_time_position_s"] == pytest.approx(3.7, abs=0.05)
    assert metrics["settling_time_heading_s"] is None


def test_adaptive_gain_turns_the_heading_error_back_but_fixed_d_does_not(paper_runs):
    # The yaw disturbance (eq. 48: 0.55-0.71 rad/s^2 over these 8 s) exceeds NFTSMC's D = 0.2,
    # so its heading error keeps growing; AFNTSMC's k_hat grows until it turns back.
    def heading(kind):
        log = paper_runs[kind]
        return log.t, np.abs(log.error[:, 2])
    t, afn = heading("afntsmc")
    _, nft = heading("nftsmc")
    last = t >= T_RUN - 1.0
    peak = np.argmax(afn)
    assert 2.0 < t[peak] < 5.0  # measured 3.46 s, |e_psi| = 0.113 rad
    assert afn[last].max() < 0.75 * afn[peak]  # measured 0.078 rad
    assert np.argmax(nft) == len(nft) - 1  # still growing at the end (0.18 rad)
    assert nft[last].min() > 2.0 * afn[last].max()
