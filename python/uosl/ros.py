"""A ROS 2 node that flies a uosl scenario (issue 33, in progress: the node's core).

    python -m uosl.ros SCENARIO [--plant P] [--set K=V ...] [--out DIR] [--lockstep]
                                [--rate R] [--command rotor_thrusts|wrench|load_position]
                                [--timeout S] [--subscribers N] [--publish-hz HZ]

It steps the scenario's plant in simulated time (``uosl.Simulator``) and publishes, stamped with
sim time, in ROS's frames (REP 103/105: ENU world ``world``, FLU body; ``uosl.frames``):

* ``/clock`` (rosgraph_msgs/Clock);
* ``/uosl/vehicle0/odom`` (nav_msgs/Odometry; the twist in the body frame);
* ``/uosl/vehicle0/rotor_thrusts`` (std_msgs/Float64MultiArray) [N];
* ``/uosl/vehicle0/cable_tension`` (geometry_msgs/Vector3Stamped): the cable's force on the load
  [N], ENU;
* ``/uosl/vehicle0/imu`` (sensor_msgs/Imu): orientation and angular velocity from the scenario's
  sensors (their noise, rates and delays), the specific force from the true acceleration over
  the control period, in FLU;
* ``/uosl/load/odom`` (nav_msgs/Odometry of the load);
* ``/uosl/markers`` (visualization_msgs/MarkerArray): the UAV, its rotors, the cable and the load.

It takes the vehicle's input on ``/uosl/vehicle0/cmd`` (std_msgs/Float64MultiArray), in the form
``--command`` names:

* ``rotor_thrusts``: ``[F1, F2, F3, F4]`` [N], quad-X numbering;
* ``wrench``: ``[thrust_up, τ_x, τ_y, τ_z]``, the collective thrust [N, up] and the body torque
  [N·m] in FLU;
* ``load_position``: ``[x, y, z]``, the load's desired position [m] in ENU, flown by the
  scenario's built-in controller (on the scenario's own reference until one arrives).

A command of the wrong size, with a NaN, or a thrust outside ``[0, max_rotor_thrust]`` is refused
with a warning naming it; the last valid one holds. With ``--lockstep`` the simulation advances
one control period only when that period's command has arrived; none within ``--timeout``
seconds ends the run with an error (what ran is still written whole with ``--out``). A command
answers a state by carrying its stamp in ``layout.dim[0]`` (``label = "stamp"``, ``size`` the
seconds, ``stride`` the nanoseconds, as ``answer_layout`` makes it); one that carries another
stamp is stale and dropped, so the node may publish a state again while it waits (every 0.2 s,
for a controller that joined late) without a late answer landing in the wrong period. Without
``--lockstep`` the node runs free at ``--rate`` times real time and takes commands as they come.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from . import frames
from . import BuiltinController, Simulator, load_scenario

COMMANDS = ("rotor_thrusts", "wrench", "load_position")
COMMAND_SIZE = {"rotor_thrusts": 4, "wrench": 4, "load_position": 3}


def check_command(form: str, data, max_thrust: float) -> tuple[np.ndarray | None, str | None]:
    """A command's values, or why they are refused (``None`` and the reason, naming the field).
    Pure, so that it is tested without ROS."""
    values = np.asarray(list(data), dtype=float)
    want = COMMAND_SIZE[form]
    if values.shape != (want,):
        return None, f"cmd.data: {form} takes {want} numbers, got {values.size}"
    bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
    if bad:
        return None, f"cmd.data[{bad[0]}]: not a finite number"
    if form == "rotor_thrusts":
        out = [i for i, f in enumerate(values) if f < 0.0 or f > max_thrust]
        if out:
            i = out[0]
            return None, (
                f"cmd.data[{i}]: rotor {i + 1}'s thrust {values[i]} N is outside "
                f"[0, {max_thrust}] N"
            )
    if form == "wrench" and not 0.0 <= values[0] <= 4.0 * max_thrust:
        return None, f"cmd.data[0]: collective thrust {values[0]} N is outside [0, {4.0 * max_thrust}] N"
    return values, None


def answer_stamp(msg) -> tuple[int, int] | None:
    """The stamp ``(sec, nanosec)`` a command answers, if it carries one."""
    dims = msg.layout.dim
    if dims and dims[0].label == "stamp":
        return int(dims[0].size), int(dims[0].stride)
    return None


def answer_layout(layout, stamp) -> None:
    """Marks a command's ``layout`` as the answer to the state stamped ``stamp``."""
    from std_msgs.msg import MultiArrayDimension

    layout.dim = [MultiArrayDimension(label="stamp", size=int(stamp.sec), stride=int(stamp.nanosec))]


def _parse(argv):
    p = argparse.ArgumentParser(prog="python -m uosl.ros", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario")
    p.add_argument("--plant", choices=["rapier", "analytic"])
    p.add_argument("--set", action="append", default=[], metavar="K=V")
    p.add_argument("--out")
    p.add_argument("--lockstep", action="store_true")
    p.add_argument("--rate", type=float, default=1.0)
    p.add_argument("--command", choices=COMMANDS, default="rotor_thrusts")
    p.add_argument("--timeout", type=float, default=10.0)
    p.add_argument("--subscribers", type=int, default=1,
                   help="lockstep: start once this many nodes listen to the odometry")
    p.add_argument("--publish-hz", type=float, default=100.0,
                   help="free-running: how often the state is published [Hz of sim time]")
    a = p.parse_args(argv)
    sets = {}
    for kv in a.set:
        k, sep, v = kv.partition("=")
        if not sep:
            p.error(f"--set {kv}: expected KEY=VALUE")
        sets[k.strip()] = v.strip()
    if not (a.rate > 0.0 and math.isfinite(a.rate)):
        p.error(f"--rate {a.rate}: a positive factor of real time")
    if not (a.timeout > 0.0 and math.isfinite(a.timeout)):
        p.error(f"--timeout {a.timeout}: a positive number of seconds")
    if a.subscribers < 1:
        p.error(f"--subscribers {a.subscribers}: at least 1")
    if not (a.publish_hz > 0.0 and math.isfinite(a.publish_hz)):
        p.error(f"--publish-hz {a.publish_hz}: a positive rate")
    return a, sets


def main(argv=None) -> int:
    a, sets = _parse(sys.argv[1:] if argv is None else argv)
    import rclpy
    from geometry_msgs.msg import Point, Vector3Stamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64MultiArray
    from visualization_msgs.msg import Marker, MarkerArray

    sc = load_scenario(a.scenario, set=sets)
    sim = Simulator(sc, plant=a.plant, record=a.out is not None)
    rate_hz = sc.rate_hz or 1.0 / sc.dt
    every = max(1, round(1.0 / (rate_hz * sc.dt)))
    steps = round(sc.duration / sc.dt)
    max_thrust = sc.vehicle["max_rotor_thrust"]
    builtin = BuiltinController(sc, "proposed") if a.command == "load_position" else None

    rclpy.init()
    node = rclpy.create_node("uosl")
    log = node.get_logger()
    pub = {
        "clock": node.create_publisher(Clock, "/clock", 10),
        "odom": node.create_publisher(Odometry, "/uosl/vehicle0/odom", 10),
        "thrusts": node.create_publisher(Float64MultiArray, "/uosl/vehicle0/rotor_thrusts", 10),
        "tension": node.create_publisher(Vector3Stamped, "/uosl/vehicle0/cable_tension", 10),
        "load": node.create_publisher(Odometry, "/uosl/load/odom", 10),
        "imu": node.create_publisher(Imu, "/uosl/vehicle0/imu", 10),
        "markers": node.create_publisher(MarkerArray, "/uosl/markers", 10),
    }
    veh = sc.vehicle
    hook = np.asarray(veh["suspension_point"], dtype=float)
    arm = veh["arm_length"] / math.sqrt(2.0)
    rotors_frd = [np.array([sx * arm, sy * arm, 0.0]) for sx, sy in ((1, 1), (-1, -1), (1, -1), (-1, 1))]
    # The true velocity at the last period's state and the acceleration since (for the IMU).
    imu_state = {"velocity": None, "acceleration": np.zeros(3), "t": None}
    inbox: list = []
    node.create_subscription(Float64MultiArray, "/uosl/vehicle0/cmd", lambda m: inbox.append(m), 10)
    held = None
    thrusts = [0.0] * 4

    def stamp(msg, t):
        msg.sec = int(t)
        msg.nanosec = int(round((t - int(t)) * 1e9))
        return msg

    def publish(t):
        s = sim.state
        c = Clock()
        stamp(c.clock, t)
        pub["clock"].publish(c)
        o = frames.odometry_enu(s["q"], s["qdot"])
        m = Odometry()
        stamp(m.header.stamp, t)
        m.header.frame_id = "world"
        m.child_frame_id = "vehicle0/base_link"
        m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = map(float, o["position"])
        q = o["orientation"]
        m.pose.pose.orientation.x, m.pose.pose.orientation.y = float(q[0]), float(q[1])
        m.pose.pose.orientation.z, m.pose.pose.orientation.w = float(q[2]), float(q[3])
        m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z = map(float, o["linear"])
        m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z = map(float, o["angular"])
        pub["odom"].publish(m)
        f = Float64MultiArray()
        f.data = [float(x) for x in thrusts]
        pub["thrusts"].publish(f)
        v = Vector3Stamped()
        stamp(v.header.stamp, t)
        v.header.frame_id = "world"
        v.vector.x, v.vector.y, v.vector.z = map(float, frames.ned_to_enu(s["cable_force"]))
        pub["tension"].publish(v)
        lo = Odometry()
        stamp(lo.header.stamp, t)
        lo.header.frame_id = "world"
        lo.child_frame_id = "load"
        lo.pose.pose.position.x, lo.pose.pose.position.y, lo.pose.pose.position.z = map(float, frames.ned_to_enu(s["load_position"]))
        lo.pose.pose.orientation.w = 1.0
        lo.twist.twist.linear.x, lo.twist.twist.linear.y, lo.twist.twist.linear.z = map(float, frames.ned_to_enu(s["load_velocity"]))
        pub["load"].publish(lo)
        # The IMU: the sensors' attitude and rates; the specific force from the true
        # acceleration over the last control period, f = Rᵀ (a − g e3), in FLU.
        e = sim.estimate
        r_est = frames.rotation_from_euler(*e["attitude"])
        r_true = frames.rotation_from_euler(*s["q"][3:6])
        vel = np.asarray(s["qdot"][0:3], dtype=float)
        if imu_state["t"] != t:  # a new period's state (not the same one published again)
            if imu_state["velocity"] is not None:
                imu_state["acceleration"] = (vel - imu_state["velocity"]) / (every * sc.dt)
            imu_state["velocity"], imu_state["t"] = vel, t
        acc = imu_state["acceleration"]
        specific = r_true.T @ (acc - np.array([0.0, 0.0, veh["gravity"]]))
        imu = Imu()
        stamp(imu.header.stamp, t)
        imu.header.frame_id = "vehicle0/base_link"
        qi = frames.quaternion_xyzw(frames.attitude_to_enu_flu(r_est))
        imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = map(float, qi)
        w_est = frames.odometry_enu(np.r_[np.zeros(3), e["attitude"], np.zeros(2)],
                                    np.r_[np.zeros(3), e["attitude_rates"], np.zeros(2)])["angular"]
        imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = map(float, w_est)
        f = frames.frd_to_flu(specific)
        imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z = map(float, f)
        pub["imu"].publish(imu)
        # Markers for RViz and Foxglove: the UAV, its rotors, the cable, the load.
        p_enu = frames.ned_to_enu(s["q"][0:3])
        hook_enu = frames.ned_to_enu(s["q"][0:3] + r_true @ hook)
        load_enu = frames.ned_to_enu(s["load_position"])
        arr = MarkerArray()

        def marker(i, kind, scale, rgba):
            mk = Marker()
            stamp(mk.header.stamp, t)
            mk.header.frame_id = "world"
            mk.ns, mk.id, mk.type, mk.action = "uosl", i, kind, Marker.ADD
            mk.scale.x, mk.scale.y, mk.scale.z = scale
            mk.color.r, mk.color.g, mk.color.b, mk.color.a = rgba
            mk.pose.orientation.w = 1.0
            return mk

        def point(x):
            return Point(x=float(x[0]), y=float(x[1]), z=float(x[2]))

        body = marker(0, Marker.CUBE, (0.16, 0.16, 0.06), (0.2, 0.4, 0.9, 1.0))
        body.pose.position = point(p_enu)
        body.pose.orientation.x, body.pose.orientation.y = float(q[0]), float(q[1])
        body.pose.orientation.z, body.pose.orientation.w = float(q[2]), float(q[3])
        rotors = marker(1, Marker.SPHERE_LIST, (0.12, 0.12, 0.02), (0.6, 0.6, 0.6, 0.8))
        rotors.points = [point(frames.ned_to_enu(s["q"][0:3] + r_true @ rp)) for rp in rotors_frd]
        cable = marker(2, Marker.LINE_STRIP, (0.01, 0.0, 0.0), (0.9, 0.9, 0.9, 1.0))
        cable.points = [point(hook_enu), point(load_enu)]
        load = marker(3, Marker.SPHERE, (0.08, 0.08, 0.08), (0.9, 0.5, 0.1, 1.0))
        load.pose.position = point(load_enu)
        arr.markers = [body, rotors, cable, load]
        pub["markers"].publish(arr)

    def take(msg, period_stamp=None):
        nonlocal held
        answered = answer_stamp(msg)
        if period_stamp is not None and answered is not None and answered != period_stamp:
            return False  # a late answer to an earlier state: stale
        values, why = check_command(a.command, msg.data, max_thrust)
        if why is not None:
            log.warning(f"refused: {why}; the last valid command holds")
            return False
        held = values
        return True

    def thrusts_now():
        if a.command == "load_position":
            # The built-in controller, on the scenario's reference until a position arrives.
            ref = dict(sim.reference)
            if held is not None:
                ref["load_position"] = frames.enu_to_ned(held)
            return [float(x) for x in builtin(sim.estimate, ref, sim.time)]
        if held is None:
            return None
        if a.command == "rotor_thrusts":
            return [float(x) for x in held]
        return ("wrench", float(held[0]), frames.flu_to_frd(held[1:4]))

    # Free-running, the state goes out at --publish-hz of sim time (a whole number of control
    # periods); in lockstep, every control period.
    publish_every = every * max(1, round(1.0 / (a.publish_hz * every * sc.dt)))
    status = 0
    try:
        if a.lockstep:
            # A state published before its controller listens is lost (volatile QoS): wait for
            # the odometry's subscribers first (the controller, and any recorder that must hear
            # every state: --subscribers).
            deadline = time.monotonic() + a.timeout
            while pub["odom"].get_subscription_count() < a.subscribers:
                if time.monotonic() > deadline:
                    found = pub["odom"].get_subscription_count()
                    raise TimeoutError(
                        f"/uosl/vehicle0/odom: {found} of {a.subscribers} subscribers within "
                        f"{a.timeout} s (--lockstep)"
                        if found
                        else f"/uosl/vehicle0/odom: no subscriber within {a.timeout} s (--lockstep)"
                    )
                rclpy.spin_once(node, timeout_sec=0.01)
        started = time.monotonic()
        for k in range(steps):
            t = k * sc.dt
            if k % every == 0:
                if a.lockstep or k % publish_every == 0:
                    publish(t)
                if a.lockstep:
                    deadline = time.monotonic() + a.timeout
                    again = time.monotonic() + 0.2
                    wanted = (int(t), int(round((t - int(t)) * 1e9)))
                    while True:
                        while inbox:
                            if take(inbox.pop(0), wanted):
                                break
                        else:
                            now = time.monotonic()
                            if now > deadline:
                                raise TimeoutError(
                                    f"/uosl/vehicle0/cmd: no valid command for t = {t:.4f} s within "
                                    f"{a.timeout} s (--lockstep)"
                                )
                            if now > again:
                                publish(t)
                                again = now + 0.2
                            rclpy.spin_once(node, timeout_sec=0.01)
                            continue
                        break
                else:
                    rclpy.spin_once(node, timeout_sec=0.0)
                    while inbox:
                        take(inbox.pop(0))
                    behind = started + t / a.rate - time.monotonic()
                    if behind > 0:
                        time.sleep(behind)
                # The command of this control period, held until the next.
                cmd = thrusts_now()
                if cmd is None:
                    # Before the first command: the vehicle's weight shared by its rotors.
                    cmd = [(veh["uav_mass"] + veh["load_mass"]) * veh["gravity"] / 4.0] * 4
            if isinstance(cmd, tuple):
                _, up, tau = cmd
                sim.step(collective=up, body_torque=[float(x) for x in tau])
            else:
                thrusts = cmd
                sim.step(rotor_thrusts=cmd)
        publish(steps * sc.dt)
        wall = time.monotonic() - started
        log.info(
            f"ran {steps} steps ({steps // every} control periods) in {wall:.3f} s: "
            f"{steps * sc.dt / wall:.2f}x real time, {wall / max(1, steps // every) * 1e6:.1f} us a period"
        )
    except TimeoutError as e:
        log.error(str(e))
        status = 3
    finally:
        if a.out is not None:
            sim.write(a.out)
        node.destroy_node()
        rclpy.shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
