"""The PD controller of pd_controller.py as a ROS 2 node: it flies a uosl node (python -m
uosl.ros) from another process, in lockstep.

    python -m uosl.ros assets/scenarios/hover_swing.toml --plant analytic --lockstep &
    python python/examples/ros_pd_controller.py assets/scenarios/hover_swing.toml

Each /uosl/vehicle0/odom (ENU/FLU, REP 103) is turned back into uosl's estimate (NED/FRD:
uosl.frames), the PD law gives the rotor thrusts, and they go out on /uosl/vehicle0/cmd. The
reference is the scenario's at t = 0 (a hover: hover_swing's is constant).
"""

import argparse
import math
import pathlib
import sys
import time

import numpy as np

import uosl
from uosl import frames
from uosl.ros import answer_layout

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from pd_controller import make_pd_controller  # noqa: E402


def estimate_of(odom) -> dict:
    """uosl's estimate (NED/FRD, ZYX Euler angles) of a nav_msgs/Odometry in ENU/FLU."""
    p = odom.pose.pose
    q = [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
    r_ned_frd = frames.WORLD @ frames.rotation_of_quaternion(q) @ frames.BODY
    theta = math.asin(max(-1.0, min(1.0, -r_ned_frd[2, 0])))
    phi = math.atan2(r_ned_frd[2, 1], r_ned_frd[2, 2])
    psi = math.atan2(r_ned_frd[1, 0], r_ned_frd[0, 0])
    tw = odom.twist.twist
    v_flu = np.array([tw.linear.x, tw.linear.y, tw.linear.z])
    w_frd = frames.flu_to_frd([tw.angular.x, tw.angular.y, tw.angular.z])
    # Euler rates from body rates: η̇ = R_v⁻¹ ω (docs/conventions.md 1.2).
    ct, st = math.cos(theta), math.sin(theta)
    cf, sf = math.cos(phi), math.sin(phi)
    rates = np.array(
        [
            w_frd[0] + (sf * w_frd[1] + cf * w_frd[2]) * st / ct,
            cf * w_frd[1] - sf * w_frd[2],
            (sf * w_frd[1] + cf * w_frd[2]) / ct,
        ]
    )
    return {
        "uav_position": frames.enu_to_ned([p.position.x, p.position.y, p.position.z]),
        "uav_velocity": r_ned_frd @ frames.flu_to_frd(v_flu),
        "attitude": np.array([phi, theta, psi]),
        "attitude_rates": rates,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--timeout", type=float, default=10.0,
                    help="seconds without odometry to stop, once it has come (the first may take a minute)")
    a = ap.parse_args(argv)
    import rclpy
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float64MultiArray

    sc = uosl.load_scenario(a.scenario)
    controller = make_pd_controller(sc)
    reference = uosl.Simulator(sc).reference
    rclpy.init()
    node = rclpy.create_node("uosl_pd_controller")
    cmd = node.create_publisher(Float64MultiArray, "/uosl/vehicle0/cmd", 10)

    def on_odom(m):
        # The node must hear the answer: wait until it listens on /uosl/vehicle0/cmd.
        while cmd.get_subscription_count() == 0:
            time.sleep(0.001)
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        if seen and t == seen[-1]:
            return  # the same state published again while the node waited: answered already
        f = controller(estimate_of(m), reference, t)
        out = Float64MultiArray()
        out.data = [float(x) for x in f]
        answer_layout(out.layout, m.header.stamp)  # this answers the state stamped t
        cmd.publish(out)
        seen.append(t)

    seen: list = []
    node.create_subscription(Odometry, "/uosl/vehicle0/odom", on_odom, 10)

    start = last = time.monotonic()
    count = 0
    while (count == 0 and time.monotonic() - start < 60.0) or time.monotonic() - last < a.timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
        if len(seen) != count:
            count, last = len(seen), time.monotonic()
    node.destroy_node()
    rclpy.shutdown()
    print(f"flew {count} control periods")
    return 0


if __name__ == "__main__":
    sys.exit(main())
