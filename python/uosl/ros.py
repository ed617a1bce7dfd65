"""A ROS 2 node that flies a uosl scenario (docs/ros.md).

    python -m uosl.ros SCENARIO [--plant P] [--set K=V ...] [--out DIR] [--dt DT] [--sample S]
                                [--rrd FILE] [-q] [--lockstep]
                                [--rate R] [--command rotor_thrusts|wrench|load_position]
                                [--timeout S] [--subscribers N] [--publish-hz HZ]
                                [--markers-hz HZ] [--ros-args -p command:=FORM -r FROM:=TO ...]

It steps the scenario's plant in simulated time (``uosl.Simulator``) and publishes, stamped with
sim time, in ROS's frames (REP 103/105: ENU world ``world``, FLU body; ``uosl.frames``), for
each vehicle ``i`` (``vehicle0`` alone, or one per ``[[vehicles]]`` entry of a team):

* ``/clock`` (rosgraph_msgs/Clock);
* ``/uosl/vehicle<i>/odom`` (nav_msgs/Odometry; the twist in the body frame);
* ``/uosl/vehicle<i>/rotor_thrusts`` (std_msgs/Float64MultiArray): the thrusts the plant got,
  after the motors [N];
* ``/uosl/vehicle<i>/cable_tension`` (geometry_msgs/Vector3Stamped): the cable's force on the
  load [N], ENU;
* ``/uosl/vehicle<i>/imu`` (sensor_msgs/Imu): orientation and angular velocity from the
  scenario's sensors (their noise, rates and delays; a team's vehicles have perfect state), the
  specific force from the true acceleration since the last published state, in FLU;
* ``/uosl/load/odom`` (nav_msgs/Odometry of the load);
* ``/uosl/markers`` (visualization_msgs/MarkerArray): each UAV, its rotors and its cable, the
  load, and the ground and the obstacles where the scenario has them.

It takes each vehicle's input on ``/uosl/vehicle<i>/cmd`` (std_msgs/Float64MultiArray), in the
form ``--command`` (or the ROS parameter ``command``) names:

* ``rotor_thrusts``: ``[F1, F2, F3, F4]`` [N], quad-X numbering;
* ``wrench``: ``[thrust_up, τ_x, τ_y, τ_z]``, the collective thrust [N, up] and the body torque
  [N·m] in FLU, mixed by the vehicle's exact allocation;
* ``load_position``: ``[x, y, z]``, the load's desired position [m] in ENU, flown by the
  scenario's own controllers (``uosl simulate``'s run, bit for bit, until one arrives; then they
  hold the load there at rest). One vehicle only.

A command of the wrong size, with a NaN, or a thrust outside ``[0, max_rotor_thrust]`` is refused
with a warning naming it; the last valid one holds. With ``--lockstep`` the simulation advances
one control period only when that period's command has arrived (every vehicle's); none within
``--timeout`` seconds ends the run with an error (exit 3; what ran is still written whole with
``--out``). A command answers a state by carrying its stamp in ``layout.dim[0]`` (``label =
"stamp"``, ``size`` the seconds, ``stride`` the nanoseconds, as ``answer_layout`` makes it); one
that carries another stamp is stale and dropped, so the node may publish a state again while it
waits (every 0.2 s, for a controller that joined late) without a late answer landing in the
wrong period. Without ``--lockstep`` the node runs free at ``--rate`` times real time, publishes
and reads commands at ``--publish-hz`` of sim time, and takes commands as they come.

An unknown command form, or a remapping (``--ros-args -r``) of a topic the node does not have,
is an error at start (exit 2), as is a bad scenario. A run that diverges is an error (exit 1)
and writes no ``--out``, as ``uosl simulate`` writes none.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from . import frames
from . import ConfigError, SimulationError, Simulator, load_scenario
from ._uosl import check_output_dir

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


def topics(vehicles: int) -> dict[str, str]:
    """Every topic of a node flying ``vehicles`` vehicles, by role (``odom0``, ``cmd1``, ...)."""
    out = {"clock": "/clock", "load": "/uosl/load/odom", "markers": "/uosl/markers"}
    for i in range(vehicles):
        for role in ("odom", "imu", "rotor_thrusts", "cable_tension", "cmd"):
            out[f"{role}{i}"] = f"/uosl/vehicle{i}/{role}"
    return out


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """The node's own arguments and ROS's (from ``--ros-args`` on, for ``rclpy.init``)."""
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return list(argv), []


def unknown_remaps(ros_args: list[str], names) -> list[str]:
    """The remapping rules (``-r``/``--remap FROM:=TO``, optionally ``node:FROM:=TO``) of
    ``ros_args`` whose ``FROM`` is a topic not among ``names``. Pure, tested without ROS."""
    bad = []
    known = set(names)
    for flag, rule in zip(ros_args, ros_args[1:]):
        if flag not in ("-r", "--remap") or ":=" not in rule:
            continue
        source = rule.split(":=", 1)[0]
        if source.startswith("__"):  # __node, __ns: the node's name and namespace
            continue
        if ":" in source and not source.startswith("/"):
            node, _, source = source.partition(":")
            if node != "uosl" or source.startswith("__"):
                continue
        if source.startswith("/") and source not in known:
            bad.append(rule)
    return bad


def _parse(argv):
    p = argparse.ArgumentParser(prog="python -m uosl.ros", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario")
    p.add_argument("--plant", choices=["rapier", "analytic"])
    p.add_argument("--set", action="append", default=[], metavar="K=V")
    p.add_argument("--out")
    p.add_argument("--dt", type=float, help="step [s] (uosl simulate's: the scenario's plant.dt)")
    p.add_argument("--sample", type=float, help="sample period of the CSV [s] (output.sample)")
    p.add_argument("--rrd", help="also record the run to this .rrd file (needs --out)")
    p.add_argument("-q", "--quiet", action="store_true", help="no closing log line")
    p.add_argument("--lockstep", action="store_true")
    p.add_argument("--rate", type=float, default=1.0)
    p.add_argument("--command", choices=COMMANDS, default="rotor_thrusts")
    p.add_argument("--timeout", type=float, default=10.0)
    p.add_argument("--subscribers", type=int, default=1,
                   help="lockstep: start once this many nodes listen to each vehicle's odometry")
    p.add_argument("--publish-hz", type=float, default=100.0,
                   help="free-running: how often the state is published and commands read [Hz of sim time]")
    p.add_argument("--markers-hz", type=float, default=30.0,
                   help="how often the markers are published, at most [Hz of sim time]")
    own, ros_args = split_ros_args(argv)
    a = p.parse_args(own)
    sets = {}
    for kv in a.set:
        k, sep, v = kv.partition("=")
        if not sep:
            p.error(f"--set {kv}: expected KEY=VALUE")
        sets[k.strip()] = v.strip()
    # uosl simulate's --dt and --sample are the scenario's own fields; --rrd records the run.
    if a.dt is not None:
        sets["plant.dt"] = repr(a.dt)
    if a.sample is not None:
        sets["output.sample"] = repr(a.sample)
    if a.rrd is not None:
        if a.out is None:
            p.error(f"--rrd {a.rrd}: the node writes its recordings with --out DIR")
        sets["record.rrd"] = "true"
    if not (a.rate > 0.0 and math.isfinite(a.rate)):
        p.error(f"--rate {a.rate}: a positive factor of real time")
    if not (a.timeout > 0.0 and math.isfinite(a.timeout)):
        p.error(f"--timeout {a.timeout}: a positive number of seconds")
    if a.subscribers < 1:
        p.error(f"--subscribers {a.subscribers}: at least 1")
    if not (a.publish_hz > 0.0 and math.isfinite(a.publish_hz)):
        p.error(f"--publish-hz {a.publish_hz}: a positive rate")
    if not (a.markers_hz > 0.0 and math.isfinite(a.markers_hz)):
        p.error(f"--markers-hz {a.markers_hz}: a positive rate")
    return a, sets, ros_args


def _fail(why: str) -> int:
    print(f"python -m uosl.ros: error: {why}", file=sys.stderr)
    return 2


def _stamp(msg, t):
    msg.sec = int(t)
    msg.nanosec = int(round((t - int(t)) * 1e9))
    return msg


def _set_xyz(target, v) -> None:
    target.x, target.y, target.z = float(v[0]), float(v[1]), float(v[2])


def _set_quaternion(target, q) -> None:
    target.x, target.y, target.z, target.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])


class _Publisher:
    """Everything the node publishes, from the Simulator's state at one stamp. Its messages are
    made once and refilled (making a ROS message in Python costs more than filling one)."""

    def __init__(self, node, sc, sim, markers_every: int):
        from geometry_msgs.msg import Point, Vector3Stamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Imu
        from std_msgs.msg import Float64MultiArray
        from visualization_msgs.msg import Marker, MarkerArray

        self.sim = sim
        self.n = n = sim.vehicles
        self.vehicles = sc.vehicles
        self.point = Point
        names = topics(n)
        qos = 10
        self.clock = node.create_publisher(Clock, names["clock"], qos)
        self.load = node.create_publisher(Odometry, names["load"], qos)
        self.markers = node.create_publisher(MarkerArray, names["markers"], qos)
        self.odom = [node.create_publisher(Odometry, names[f"odom{i}"], qos) for i in range(n)]
        self.imu = [node.create_publisher(Imu, names[f"imu{i}"], qos) for i in range(n)]
        self.thrusts = [node.create_publisher(Float64MultiArray, names[f"rotor_thrusts{i}"], qos)
                        for i in range(n)]
        self.tension = [node.create_publisher(Vector3Stamped, names[f"cable_tension{i}"], qos)
                        for i in range(n)]
        self.clock_msg = Clock()
        self.odom_msg, self.imu_msg, self.thrust_msg, self.tension_msg = [], [], [], []
        for i in range(n):
            m = Odometry()
            m.header.frame_id, m.child_frame_id = "world", f"vehicle{i}/base_link"
            self.odom_msg.append(m)
            u = Imu()
            u.header.frame_id = f"vehicle{i}/base_link"
            self.imu_msg.append(u)
            self.thrust_msg.append(Float64MultiArray())
            v = Vector3Stamped()
            v.header.frame_id = "world"
            self.tension_msg.append(v)
        self.load_msg = Odometry()
        self.load_msg.header.frame_id, self.load_msg.child_frame_id = "world", "load"
        self.load_msg.pose.pose.orientation.w = 1.0
        self.rotors_frd = []
        for v in self.vehicles:
            arm = v["arm_length"] / math.sqrt(2.0)
            self.rotors_frd.append([np.array([sx * arm, sy * arm, 0.0])
                                    for sx, sy in ((1, 1), (-1, -1), (1, -1), (-1, 1))])
        self.hooks = [np.asarray(v["suspension_point"], dtype=float) for v in self.vehicles]
        self.gravity = [np.array([0.0, 0.0, v["gravity"]]) for v in self.vehicles]

        def marker(ns, i, kind, scale, rgba):
            mk = Marker()
            mk.header.frame_id = "world"
            mk.ns, mk.id, mk.type, mk.action = ns, i, kind, Marker.ADD
            _set_xyz(mk.scale, scale)
            mk.color.r, mk.color.g, mk.color.b, mk.color.a = rgba
            mk.pose.orientation.w = 1.0
            return mk

        # The markers: per vehicle its body, rotors and cable; the load; the surfaces (fixed).
        self.marker_msg = MarkerArray()
        self.body_markers, self.rotor_markers, self.cable_markers = [], [], []
        for i in range(n):
            ns = f"vehicle{i}"
            self.body_markers.append(marker(ns, 0, Marker.CUBE, (0.16, 0.16, 0.06), (0.2, 0.4, 0.9, 1.0)))
            self.rotor_markers.append(marker(ns, 1, Marker.SPHERE_LIST, (0.12, 0.12, 0.02), (0.6, 0.6, 0.6, 0.8)))
            self.cable_markers.append(marker(ns, 2, Marker.LINE_STRIP, (0.01, 0.0, 0.0), (0.9, 0.9, 0.9, 1.0)))
        self.load_marker = marker("load", 0, Marker.SPHERE, (0.08, 0.08, 0.08), (0.9, 0.5, 0.1, 1.0))
        surfaces = []
        ground = sc.terrain["ground"]
        self.ground_marker = None
        if ground is not None:
            # A thin 20 m square centred under the first UAV, its top at the ground (NED z).
            self.ground_marker = marker("ground", 0, Marker.CUBE, (20.0, 20.0, 0.01), (0.35, 0.35, 0.35, 0.6))
            self.ground_z = -float(ground) - 0.005
            surfaces.append(self.ground_marker)
        for j, ob in enumerate(sc.terrain["obstacles"]):
            b = marker("obstacles", j, Marker.CUBE, frames.ned_to_enu_size(ob["size"]), (0.55, 0.45, 0.35, 0.9))
            b.pose.position = self._point(frames.ned_to_enu(ob["center"]))
            surfaces.append(b)
        self.all_markers = [*self.body_markers, *self.rotor_markers, *self.cable_markers,
                            self.load_marker, *surfaces]
        self.marker_msg.markers = self.all_markers
        self.markers_every = max(1, markers_every)
        self.published = 0
        # Each vehicle's true velocity at the last published state, and its acceleration over
        # the interval before it (for the IMU's specific force).
        self.last_velocity = [None] * n
        self.acceleration = [np.zeros(3) for _ in range(n)]
        self.last_t = None

    def _point(self, x):
        return self.point(x=float(x[0]), y=float(x[1]), z=float(x[2]))

    def publish(self, t: float) -> None:
        s = self.sim.state
        qs, qdots = np.atleast_2d(s["q"]), np.atleast_2d(s["qdot"])
        forces = np.atleast_2d(s["cable_force"])
        thrusts = np.atleast_2d(self.sim.rotor_thrusts)
        ends = np.atleast_2d(s.get("cable_ends", s["load_position"]))
        # Sensors for one vehicle; a team's vehicles have perfect state.
        estimate = None if self.n > 1 else self.sim.estimate
        new_period = self.last_t != t
        since = None if self.last_t is None or not new_period else t - self.last_t
        self.last_t = t
        _stamp(self.clock_msg.clock, t)
        self.clock.publish(self.clock_msg)
        draw = self.published % self.markers_every == 0
        self.published += 1
        for i in range(self.n):
            q, qdot = qs[i], qdots[i]
            o = frames.odometry_enu(q, qdot)
            m = self.odom_msg[i]
            _stamp(m.header.stamp, t)
            _set_xyz(m.pose.pose.position, o["position"])
            _set_quaternion(m.pose.pose.orientation, o["orientation"])
            _set_xyz(m.twist.twist.linear, o["linear"])
            _set_xyz(m.twist.twist.angular, o["angular"])
            self.odom[i].publish(m)
            f = self.thrust_msg[i]
            f.data = [float(x) for x in thrusts[i]]
            self.thrusts[i].publish(f)
            v = self.tension_msg[i]
            _stamp(v.header.stamp, t)
            _set_xyz(v.vector, frames.ned_to_enu(forces[i]))
            self.tension[i].publish(v)
            # The IMU: the sensors' attitude and rates; the specific force from the true
            # acceleration since the last published state (the control period in lockstep),
            # f = Rᵀ (a − g e3), in FLU (docs/ros.md 2).
            r_true = frames.rotation_from_euler(*q[3:6])
            vel = np.asarray(qdot[0:3], dtype=float)
            if new_period:  # a new state (not the same one published again)
                if since is not None and since > 0.0:
                    self.acceleration[i] = (vel - self.last_velocity[i]) / since
                self.last_velocity[i] = vel
            specific = r_true.T @ (self.acceleration[i] - self.gravity[i])
            if estimate is not None:
                attitude, rates = estimate["attitude"], estimate["attitude_rates"]
                r_est = frames.rotation_from_euler(*attitude)
                w = frames.odometry_enu(np.r_[np.zeros(3), attitude, np.zeros(2)],
                                        np.r_[np.zeros(3), rates, np.zeros(2)])["angular"]
                orientation = frames.quaternion_xyzw(frames.attitude_to_enu_flu(r_est))
            else:
                w, orientation = o["angular"], o["orientation"]
            imu = self.imu_msg[i]
            _stamp(imu.header.stamp, t)
            _set_quaternion(imu.orientation, orientation)
            _set_xyz(imu.angular_velocity, w)
            _set_xyz(imu.linear_acceleration, frames.frd_to_flu(specific))
            self.imu[i].publish(imu)
            if draw:
                body = self.body_markers[i]
                body.pose.position = self._point(o["position"])
                _set_quaternion(body.pose.orientation, o["orientation"])
                self.rotor_markers[i].points = [
                    self._point(frames.ned_to_enu(q[0:3] + r_true @ rp)) for rp in self.rotors_frd[i]
                ]
                self.cable_markers[i].points = [
                    self._point(frames.ned_to_enu(q[0:3] + r_true @ self.hooks[i])),
                    self._point(frames.ned_to_enu(ends[i])),
                ]
        lo = self.load_msg
        _stamp(lo.header.stamp, t)
        load_enu = frames.ned_to_enu(s["load_position"])
        _set_xyz(lo.pose.pose.position, load_enu)
        _set_xyz(lo.twist.twist.linear, frames.ned_to_enu(s["load_velocity"]))
        self.load.publish(lo)
        if draw:
            self.load_marker.pose.position = self._point(load_enu)
            if self.ground_marker is not None:
                first = frames.ned_to_enu(qs[0][0:3])
                self.ground_marker.pose.position = self._point([first[0], first[1], self.ground_z])
            for mk in self.all_markers:
                _stamp(mk.header.stamp, t)
            self.markers.publish(self.marker_msg)


def main(argv=None) -> int:
    a, sets, ros_args = _parse(sys.argv[1:] if argv is None else argv)
    try:
        sc = load_scenario(a.scenario, set=sets)
        if a.out is not None:
            check_output_dir(a.out)  # before the run, as `uosl simulate` checks it
    except ConfigError as e:
        return _fail(str(e))
    n = len(sc.vehicles)
    bad = unknown_remaps(ros_args, topics(n).values())
    if bad:
        return _fail(
            f"--ros-args -r {bad[0]}: the node has no topic {bad[0].split(':=')[0]!r} "
            f"(it has {', '.join(sorted(topics(n).values()))})"
        )

    import rclpy
    from std_msgs.msg import Float64MultiArray

    rclpy.init(args=["uosl", *ros_args] if ros_args else None)
    node = rclpy.create_node("uosl")
    try:
        # The form is a ROS parameter too (`--ros-args -p command:=wrench`), checked here.
        form = node.declare_parameter("command", a.command).value
        if form not in COMMANDS:
            return _fail(f"parameter command: {form!r} is not one of {', '.join(COMMANDS)}")
        if form == "load_position" and n > 1:
            return _fail(
                "--command load_position: a team's controllers are flown by `uosl simulate`; "
                "the node takes a team's rotor_thrusts or wrench"
            )
        try:
            sim = Simulator(sc, plant=a.plant, record=a.out is not None, builtin=form == "load_position")
        except (ConfigError, ValueError) as e:
            return _fail(str(e))
        return _fly(a, sc, sim, node, form, Float64MultiArray)
    finally:
        node.destroy_node()
        rclpy.shutdown()


def _fly(a, sc, sim, node, form, command_type) -> int:
    import queue
    import threading

    from rclpy.executors import SingleThreadedExecutor

    log = node.get_logger()
    rate_hz = sc.rate_hz or 1.0 / sc.dt
    every = max(1, round(1.0 / (rate_hz * sc.dt)))
    steps = round(sc.duration / sc.dt)
    n = sim.vehicles
    max_thrust = [v["max_rotor_thrust"] for v in sc.vehicles]
    hover = [[v["hover_rotor_thrust"]] * 4 for v in sc.vehicles]
    if n > 1:
        hover = [list(map(float, r)) for r in sim.team_rotor_thrusts]  # the team's hover
    # Free-running, the state goes out (and commands are read) at --publish-hz of sim time, a
    # whole number of control periods; in lockstep, every control period. The markers go out
    # at --markers-hz of sim time (a display needs no more).
    chunk = every if a.lockstep else every * max(1, round(1.0 / (a.publish_hz * every * sc.dt)))
    markers_every = max(1, round(1.0 / (a.markers_hz * chunk * sc.dt)))
    out = _Publisher(node, sc, sim, markers_every)
    names = topics(n)
    # Commands land in this queue. Free-running, an executor spins the node on a thread of its
    # own, so the loop pays nothing to look for them; in lockstep the loop spins it while it
    # waits (a second thread there only adds its handoffs to the round trip: 1.26 ms a period
    # against 0.80).
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    for i in range(n):
        node.create_subscription(command_type, names[f"cmd{i}"],
                                 lambda m, i=i: inbox.put((i, m)), 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = None
    if not a.lockstep:
        spinner = threading.Thread(target=executor.spin, name="uosl-ros-spin", daemon=True)
        spinner.start()
    held: list = [None] * n
    fresh = False  # a load position arrived since the last period

    def take(i, msg, period_stamp=None):
        nonlocal fresh
        answered = answer_stamp(msg)
        if period_stamp is not None and answered is not None and answered != period_stamp:
            return False  # a late answer to an earlier state: stale
        values, why = check_command(form, msg.data, max_thrust[i])
        if why is not None:
            log.warning(f"{names[f'cmd{i}']}: refused: {why}; the last valid command holds")
            return False
        held[i] = values
        fresh = True
        return True

    def rows_now():
        """Each vehicle's rotor thrusts for this period (before any command: its hover)."""
        rows = []
        for i in range(n):
            h = held[i]
            if h is None:
                rows.append(hover[i])
            elif form == "rotor_thrusts":
                rows.append([float(x) for x in h])
            else:  # wrench: FLU torque to FRD, mixed in Rust by the vehicle's allocation
                rows.append(list(sim.mix(float(h[0]), [float(x) for x in frames.flu_to_frd(h[1:4])], i)))
        return rows

    def advance(count):
        """``count`` plant steps with this period's input."""
        nonlocal fresh
        if form == "load_position":
            hold = frames.enu_to_ned(held[0]) if fresh and held[0] is not None else None
            fresh = False
            sim.fly(count, load_position=None if hold is None else [float(x) for x in hold])
            return
        rows = rows_now()
        thrusts = rows if n > 1 else rows[0]
        for _ in range(count):
            sim.step(rotor_thrusts=thrusts)

    status = 0
    try:
        if a.lockstep:
            # A state published before its controller listens is lost (volatile QoS): wait for
            # every odometry topic's subscribers first (the controller, and any recorder that
            # must hear every state: --subscribers).
            deadline = time.monotonic() + a.timeout
            while True:
                counts = [p.get_subscription_count() for p in out.odom]
                short = [i for i, c in enumerate(counts) if c < a.subscribers]
                if not short:
                    break
                if time.monotonic() > deadline:
                    i = short[0]
                    raise TimeoutError(
                        f"{names[f'odom{i}']}: {counts[i]} of {a.subscribers} subscribers within "
                        f"{a.timeout} s (--lockstep)"
                        if counts[i]
                        else f"{names[f'odom{i}']}: no subscriber within {a.timeout} s (--lockstep)"
                    )
                executor.spin_once(timeout_sec=0.01)
        started = time.monotonic()
        for k in range(0, steps, chunk):
            t = k * sc.dt
            out.publish(t)
            if a.lockstep:
                deadline = time.monotonic() + a.timeout
                again = time.monotonic() + 0.2
                wanted = (int(t), int(round((t - int(t)) * 1e9)))
                answered = [False] * n
                while not all(answered):
                    now = time.monotonic()
                    if now > deadline:
                        i = answered.index(False)
                        raise TimeoutError(
                            f"{names[f'cmd{i}']}: no valid command for t = {t:.4f} s within "
                            f"{a.timeout} s (--lockstep)"
                        )
                    if now > again:
                        out.publish(t)
                        again = now + 0.2
                    executor.spin_once(timeout_sec=max(0.0, min(0.01, again - now, deadline - now)))
                    while not inbox.empty():
                        i, msg = inbox.get()
                        if not answered[i] and take(i, msg, wanted):
                            answered[i] = True
            else:
                while not inbox.empty():
                    take(*inbox.get())
                behind = started + t / a.rate - time.monotonic()
                if behind > 0:
                    time.sleep(behind)
            # This period's command, held over it (a free-running chunk is whole periods).
            advance(min(chunk, steps - k))
        out.publish(steps * sc.dt)
        wall = time.monotonic() - started
        periods = max(1, steps // every)
        (log.debug if a.quiet else log.info)(
            f"ran {steps} steps ({periods} control periods) in {wall:.3f} s: "
            f"{steps * sc.dt / wall:.2f}x real time, {wall / periods * 1e6:.1f} us a period"
        )
    except TimeoutError as e:
        # What ran is whole: written below.
        log.error(str(e))
        status = 3
    except KeyboardInterrupt:
        # Stopped by hand: what ran is whole, and written below.
        log.warning(f"interrupted at t = {sim.time:.3f} s")
        status = 130
    except SimulationError as e:
        # A run that diverged is not written, as `uosl simulate` writes none.
        log.error(f"{a.scenario}: {e}")
        return 1
    finally:
        executor.shutdown(timeout_sec=1.0)
        if spinner is not None:
            spinner.join(timeout=1.0)
    if a.out is not None:
        try:
            sim.write(a.out, rrd=a.rrd)
        except (ConfigError, SimulationError, ValueError) as e:
            return _fail(str(e))
    return status


if __name__ == "__main__":
    sys.exit(main())
