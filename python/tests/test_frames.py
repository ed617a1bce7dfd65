"""uosl's NED/FRD against ROS's ENU/FLU (REP 103), python/uosl/frames.py: each convention's
meaning checked on cases whose answer is known by hand, and the conversions' algebra at random
attitudes (exact: signed permutations introduce no rounding; the quaternion round trip is
within 1e-12)."""

import math

import numpy as np
import pytest

from uosl import frames


def test_the_world_and_body_maps_are_proper_rotations_that_undo_themselves():
    for m in (frames.WORLD, frames.BODY):
        assert np.array_equal(m @ m, np.eye(3))
        assert np.linalg.det(m) == pytest.approx(1.0)


def test_positions_and_velocities_by_hand():
    # 1 m north, 2 m east, 3 m up (z = -3 down) is x = 2 east, y = 1 north, z = 3 up.
    assert np.array_equal(frames.ned_to_enu([1.0, 2.0, -3.0]), [2.0, 1.0, 3.0])
    assert np.array_equal(frames.enu_to_ned([2.0, 1.0, 3.0]), [1.0, 2.0, -3.0])
    # A rate about the body's right axis (pitch up, FRD y) is about its left axis, negated.
    assert np.array_equal(frames.frd_to_flu([0.1, 0.2, 0.3]), [0.1, -0.2, -0.3])


def test_heading_north_level_is_a_quarter_turn_about_up():
    # ψ = 0 faces north; in ENU north is +y, so FLU's x points along +y: +90° about z.
    r = frames.attitude_to_enu_flu(frames.rotation_from_euler(0.0, 0.0, 0.0))
    q = frames.quaternion_xyzw(r)
    s = math.sqrt(0.5)
    assert np.allclose(q, [0.0, 0.0, s, s], atol=1e-15)
    for psi in np.linspace(-3.0, 3.0, 13):
        r = frames.attitude_to_enu_flu(frames.rotation_from_euler(0.0, 0.0, psi))
        enu_yaw = math.atan2(r[1, 0], r[0, 0])
        want = math.atan2(math.sin(math.pi / 2 - psi), math.cos(math.pi / 2 - psi))
        assert enu_yaw == pytest.approx(want, abs=1e-12)


def test_nose_up_stays_nose_up():
    # θ > 0 is nose up in NED/FRD: the forward axis climbs, so its ENU z is +sin θ.
    theta = 0.3
    r = frames.attitude_to_enu_flu(frames.rotation_from_euler(0.0, theta, 0.0))
    assert r[2, 0] == pytest.approx(math.sin(theta), abs=1e-15)
    # Roll right (φ > 0 in FRD): the left axis (FLU +y) rises.
    r = frames.attitude_to_enu_flu(frames.rotation_from_euler(0.2, 0.0, 0.0))
    assert r[2, 1] == pytest.approx(math.sin(0.2), abs=1e-15)


def test_odometry_twist_is_in_the_body_frame():
    q = np.zeros(8)
    qd = np.zeros(8)
    qd[0] = 1.0  # north at 1 m/s
    # Facing north: straight ahead.
    o = frames.odometry_enu(q, qd)
    assert np.allclose(o["linear"], [1.0, 0.0, 0.0], atol=1e-15)
    # Facing east (ψ = 90°): north is to the left, +y in FLU.
    q[5] = math.pi / 2
    o = frames.odometry_enu(q, qd)
    assert np.allclose(o["linear"], [0.0, 1.0, 0.0], atol=1e-15)
    # A clockwise yaw rate seen from above (ψ̇ > 0, NED) is negative about FLU's up axis.
    qd[:] = 0.0
    qd[5] = 0.5
    o = frames.odometry_enu(q, qd)
    assert np.allclose(o["angular"], [0.0, 0.0, -0.5], atol=1e-15)


def test_conversions_commute_with_the_attitude_at_random_states():
    rng = np.random.default_rng(7)
    for _ in range(200):
        eta = rng.uniform([-1.4, -1.4, -math.pi], [1.4, 1.4, math.pi])
        r = frames.rotation_from_euler(*eta)
        r_ros = frames.attitude_to_enu_flu(r)
        v = rng.normal(size=3)
        # A body vector rotated to the world, either side of the edge, is the same vector.
        assert np.array_equal(frames.ned_to_enu(r @ v), frames.WORLD @ r @ v)
        assert np.allclose(r_ros @ frames.frd_to_flu(v), frames.ned_to_enu(r @ v), atol=1e-15)
        assert np.allclose(r_ros @ r_ros.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(r_ros) == pytest.approx(1.0, abs=1e-14)
        q = frames.quaternion_xyzw(r_ros)
        assert q[3] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-15
        assert np.allclose(frames.rotation_of_quaternion(q), r_ros, atol=1e-12)
