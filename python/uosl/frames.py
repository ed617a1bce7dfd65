"""uosl's frames and ROS's, converted at the edge (REP 103, REP 105).

uosl works in NED for the world (x north, y east, z down) and FRD for the body (x forward, y
right, z down), as the paper and the aerospace convention do (docs/conventions.md 1). ROS works
in ENU for the world (x east, y north, z up) and FLU for the body (x forward, y left, z up). This
module is the one place the two meet. Nothing inside uosl turns a frame; a ROS interface converts
here, once, on its way out and in.

Every conversion is a fixed signed permutation, so it is exact in floating point (no rounding
enters). The matrices:

* world, ``v_enu = W v_ned`` with ``W = [[0, 1, 0], [1, 0, 0], [0, 0, -1]]``;
* body, ``v_flu = B v_frd`` with ``B = diag(1, -1, -1)``;
* attitude, ``R_enu_flu = W R_ned_frd B`` (``R`` maps body vectors to world vectors).

Both matrices are their own inverses, so the same functions convert back.
"""

from __future__ import annotations

import math

import numpy as np

WORLD = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""``W``: NED to ENU (and back): swap north and east, flip down to up."""

BODY = np.diag([1.0, -1.0, -1.0])
"""``B``: FRD to FLU (and back): flip right to left and down to up."""


def ned_to_enu(v) -> np.ndarray:
    """A world vector (position, velocity, force) from NED to ENU."""
    return WORLD @ np.asarray(v, dtype=float)


def enu_to_ned(v) -> np.ndarray:
    """A world vector from ENU to NED."""
    return WORLD @ np.asarray(v, dtype=float)


def ned_to_enu_size(size) -> np.ndarray:
    """A box's edge lengths along NED's axes, along ENU's (x and y trade places)."""
    return np.abs(WORLD @ np.asarray(size, dtype=float))


def frd_to_flu(v) -> np.ndarray:
    """A body vector (angular rate, specific force, torque) from FRD to FLU."""
    return BODY @ np.asarray(v, dtype=float)


def flu_to_frd(v) -> np.ndarray:
    """A body vector from FLU to FRD."""
    return BODY @ np.asarray(v, dtype=float)


def rotation_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """``R_ned_frd`` of ZYX Euler angles [rad] (docs/conventions.md 1.2): ``Rz(ψ) Ry(θ) Rx(φ)``."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    )


def attitude_to_enu_flu(r_ned_frd) -> np.ndarray:
    """``R_enu_flu = W R_ned_frd B``: the body-to-world rotation in ROS's frames."""
    return WORLD @ np.asarray(r_ned_frd, dtype=float) @ BODY


def quaternion_xyzw(r) -> np.ndarray:
    """The unit quaternion ``[x, y, z, w]`` (ROS's order, ``w ≥ 0``) of a rotation matrix."""
    r = np.asarray(r, dtype=float)
    t = np.trace(r)
    if t > 0.0:
        s = math.sqrt(t + 1.0) * 2.0
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, 0.25 * s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2.0
        q = [0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s]
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2.0
        q = [(r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2.0
        q = [(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s, (r[1, 0] - r[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


def rotation_of_quaternion(q_xyzw) -> np.ndarray:
    """The rotation matrix of a unit quaternion ``[x, y, z, w]``."""
    x, y, z, w = (float(c) for c in q_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def odometry_enu(q, qdot) -> dict[str, np.ndarray]:
    """A UAV's state in uosl's coordinates (``q``, ``qdot``: NED position [m], ZYX Euler angles
    [rad], swing angles, and their rates) as a ROS odometry in REP 103/105 frames: ``position``
    in ENU, ``orientation`` (x, y, z, w) of FLU in ENU, and the twist in the body frame FLU, as
    nav_msgs/Odometry carries it (``child_frame_id``): ``linear`` [m/s] and ``angular``
    [rad/s]."""
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    phi, theta, psi = q[3:6]
    r = rotation_from_euler(phi, theta, psi)
    # Body rates from Euler rates (docs/conventions.md 1.2): ω = R_v η̇.
    dphi, dtheta, dpsi = qdot[3:6]
    omega_frd = np.array(
        [
            dphi - math.sin(theta) * dpsi,
            math.cos(phi) * dtheta + math.sin(phi) * math.cos(theta) * dpsi,
            -math.sin(phi) * dtheta + math.cos(phi) * math.cos(theta) * dpsi,
        ]
    )
    velocity_frd = r.T @ qdot[0:3]
    return {
        "position": ned_to_enu(q[0:3]),
        "orientation": quaternion_xyzw(attitude_to_enu_flu(r)),
        "linear": frd_to_flu(velocity_frd),
        "angular": frd_to_flu(omega_frd),
    }
