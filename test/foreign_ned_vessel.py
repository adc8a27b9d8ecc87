"""A lab stack of the CyberShip Software Suite's kind, written independently of the package.

Run as a process: ``python test/foreign_ned_vessel.py --mode wrench --duration 60 --out x.npz``.

The vessel is a 24 kg "shoebox" hull (1.0 m x 0.3 m x 0.08 m of water; not CyberShip II), with
diagonal added mass, linear damping and quadratic surge drag, Coriolis from its mass matrix,
and body force limits ``LIMITS``. Everything on the wire is marine: ``nav_msgs/Odometry`` on
``measurement/odom`` with ``header.frame_id = world`` (NED, z down) and ``child_frame_id =
base_link_ned`` (FRD), the quaternion the NED attitude; the command is ``geometry_msgs/Wrench``
on ``control/force/command`` in body FRD. No code of ``usv_control`` or ``usv_msgs_py`` builds or
reads these messages.

It steps in lockstep, as a simulator that owns time: publish the state stamped ``k dt`` (and
``/clock``), wait for a command received after it, apply it (clipped to the limits) for
``dt``, publish the next. ``--mode pid`` runs the stack's own law instead, a PID with
feed-forward of the exact model (pole placement, ``OMEGA``), on the analytic reference it is
given: the baseline a lab would compare with. The true states and applied wrenches go to
``--out`` (npz) at the end.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

DT = 0.01
#: |X| N, |Y| N, |N| N m the hull's thrusters can give.
LIMITS = np.array([2.0, 1.5, 0.5])
RHO, L, B, T = 1000.0, 1.0, 0.3, 0.08
MASS = RHO * L * B * T                       # 24 kg
IZ = MASS * (L * L + B * B) / 12.0           # 2.18 kg m^2
M = np.diag([1.1 * MASS, 1.3 * MASS, 1.2 * IZ])
D_LIN = np.diag([4.0, 15.0, 1.5])
X_UU = 10.0                                  # quadratic surge drag [kg/m]
OMEGA, ZETA = 0.6, 1.0                       # PID poles [rad/s], damping ratio


def rotation(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def forces(nu: np.ndarray) -> np.ndarray:
    """Coriolis and damping forces ``C(nu) nu + D(nu) nu`` (FRD)."""
    u, v, r = nu
    m11, m22 = M[0, 0], M[1, 1]
    coriolis = np.array([-m22 * v * r, m11 * u * r, (m22 - m11) * u * v])
    return coriolis + D_LIN @ nu + np.array([X_UU * abs(u) * u, 0.0, 0.0])


def derivative(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    eta, nu = x[:3], x[3:]
    return np.concatenate([rotation(eta[2]) @ nu, np.linalg.solve(M, tau - forces(nu))])


def step(x: np.ndarray, tau: np.ndarray, dt: float, substeps: int = 5) -> np.ndarray:
    h = dt / substeps
    for _ in range(substeps):
        k1 = derivative(x, tau)
        k2 = derivative(x + 0.5 * h * k1, tau)
        k3 = derivative(x + 0.5 * h * k2, tau)
        k4 = derivative(x + h * k3, tau)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


class PidFeedForward:
    """The lab's law: body-frame PID on the pose error plus a model's feed-forward.

    ``model`` is the ``(M, forces)`` the lab believes in: the hull's own (the best case) or
    the CyberShip II model the package's controller is given (the same knowledge).
    """

    def __init__(self, reference, model=None) -> None:
        self.reference = reference
        self.m, self.forces = (M, forces) if model is None else model
        self.kp = self.m * OMEGA ** 2
        self.kd = 2.0 * ZETA * OMEGA * self.m
        self.ki = self.kp * OMEGA / 10.0
        self.integral = np.zeros(3)

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        ref = self.reference.sample(t)
        eta, nu = x[:3], x[3:]
        rt = rotation(eta[2]).T
        error = eta - ref.x_r
        error[2] = math.remainder(error[2], 2.0 * math.pi)
        e_body = rt @ error
        nu_d = rt @ ref.x_r_dot
        s_r = np.array([[0.0, -nu[2], 0.0], [nu[2], 0.0, 0.0], [0.0, 0.0, 0.0]])
        nu_d_dot = rt @ ref.x_r_ddot - s_r @ nu_d
        tau = self.m @ nu_d_dot + self.forces(nu_d) - self.kp @ e_body - self.kd @ (nu - nu_d) \
            - self.ki @ self.integral
        clipped = np.clip(tau, -LIMITS, LIMITS)
        if np.array_equal(clipped, tau):  # conditional integration: no windup at a limit
            self.integral += e_body * DT
        return clipped


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", choices=("wrench", "pid"), default="wrench")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--circle", type=float, nargs=2, default=(2.0, 0.1),
                    help="pid mode: circle radius [m] and rate [rad/s] from the origin")
    ap.add_argument("--pid-model", choices=("exact", "cybership2"), default="exact",
                    help="pid mode: the model of the feed-forward")
    ap.add_argument("--start", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                    help="initial NED pose [x m, y m, psi rad], at rest")
    ap.add_argument("--wait-s", type=float, default=60.0,
                    help="give up when no command comes for this long (wall)")
    args = ap.parse_args(argv)

    import rclpy
    from geometry_msgs.msg import Wrench
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock

    rclpy.init()
    node = rclpy.create_node("voyager_simulator")
    odom_pub = node.create_publisher(Odometry, "measurement/odom", 1)
    clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=1))
    inbox: list[np.ndarray] = []

    def on_command(msg: Wrench) -> None:
        inbox.append(np.array([msg.force.x, msg.force.y, msg.torque.z]))

    node.create_subscription(Wrench, "control/force/command", on_command, 10)
    law = None
    if args.mode == "pid":
        from usv_control.control.trajectories import Circle  # the reference only

        model = None
        if args.pid_model == "cybership2":
            from usv_sim.cybership2 import CyberShip2

            cs2 = CyberShip2()
            model = (cs2.M, lambda nu: (cs2.coriolis(nu) + cs2.damping(nu)) @ nu)
        law = PidFeedForward(Circle(args.circle[0], args.circle[1], 2.0, (0.0, 0.0)), model)

    def publish(k: int, x: np.ndarray) -> None:
        sec, nanosec = divmod(k * 10_000_000, 1_000_000_000)
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.header.frame_id, msg.child_frame_id = "world", "base_link_ned"
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x[0]), float(x[1])
        msg.pose.pose.orientation.z = math.sin(0.5 * x[2])
        msg.pose.pose.orientation.w = math.cos(0.5 * x[2])
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(x[3]), float(x[4])
        msg.twist.twist.angular.z = float(x[5])
        clock = Clock()
        clock.clock = msg.header.stamp
        clock_pub.publish(clock)
        odom_pub.publish(msg)

    x = np.zeros(6)
    x[:3] = args.start
    steps = int(round(args.duration / DT))
    log_x, log_tau = np.empty((steps, 6)), np.empty((steps, 3))
    try:
        for k in range(steps):
            if law is not None:
                tau = law(k * DT, x)
            else:
                inbox.clear()
                publish(k, x)
                last_send, deadline = time.monotonic(), time.monotonic() + args.wait_s
                while not inbox:
                    rclpy.spin_once(node, timeout_sec=0.01)
                    if time.monotonic() > deadline:
                        print(f"no command for step {k} within {args.wait_s} s", flush=True)
                        return 3
                    if time.monotonic() - last_send > 0.2:  # a late joiner: say it again
                        publish(k, x)
                        last_send = time.monotonic()
                tau = np.clip(inbox[-1], -LIMITS, LIMITS)
            log_x[k], log_tau[k] = x, tau
            x = step(x, tau, DT)
            if k % 1000 == 0:
                print(f"t = {k * DT:.1f} s", flush=True)
        np.savez(args.out, t=np.arange(steps) * DT, x=log_x, tau=log_tau, limits=LIMITS)
        print("done", flush=True)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
