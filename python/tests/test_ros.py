"""The ROS 2 node (python/uosl/ros.py, docs/ros.md): its checks (pure), the Simulator it flies
(the scenario's own controllers with a commanded load position), and, where rclpy is installed,
the node and its controllers in separate processes over DDS, confined to the machine
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a domain id of each test's own)."""

import csv
import json
import os
import pathlib
import subprocess
import sys
import time

import numpy as np
import pytest

import uosl
import uosl.frames
from uosl.ros import check_command, topics, unknown_remaps

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "assets" / "scenarios" / "hover_swing.toml"
UOSL_BIN = os.environ.get("UOSL_BIN", str(ROOT / "target" / "release" / "uosl"))


def test_a_bad_command_is_refused_naming_its_field():
    ok, why = check_command("rotor_thrusts", [3.0, 3.0, 3.0, 3.0], 10.0)
    assert why is None and np.array_equal(ok, [3.0] * 4)
    for data, field, words in [
        ([3.0, 3.0, 3.0], "cmd.data", "takes 4 numbers, got 3"),
        ([3.0, float("nan"), 3.0, 3.0], "cmd.data[1]", "not a finite"),
        ([3.0, 3.0, 11.0, 3.0], "cmd.data[2]", "rotor 3's thrust 11.0 N is outside [0, 10.0]"),
        ([3.0, -0.5, 3.0, 3.0], "cmd.data[1]", "outside"),
    ]:
        values, why = check_command("rotor_thrusts", data, 10.0)
        assert values is None and why.startswith(field) and words in why, why
    assert check_command("wrench", [50.0, 0, 0, 0], 10.0)[1].startswith("cmd.data[0]")
    assert check_command("load_position", [0.0, 0.0], 10.0)[1] == (
        "cmd.data: load_position takes 3 numbers, got 2"
    )


LISTENER = """
import json, sys, time
import rclpy
from nav_msgs.msg import Odometry
rclpy.init()
node = rclpy.create_node("uosl_test_listener")
heard = []
def on_odom(m):
    p, q = m.pose.pose.position, m.pose.pose.orientation
    heard.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                  [p.x, p.y, p.z], [q.x, q.y, q.z, q.w]))
node.create_subscription(Odometry, "/uosl/vehicle0/odom", on_odom, 1000)
start, last, count = time.monotonic(), time.monotonic(), 0
while time.monotonic() - last < 2.0 and time.monotonic() - start < 60.0:
    rclpy.spin_once(node, timeout_sec=0.05)
    if len(heard) != count or count == 0 and time.monotonic() - start < 40.0:
        count, last = len(heard), time.monotonic()
json.dump(heard, open(sys.argv[1], "w"))
print("heard", len(heard))
"""


def _env(domain: int) -> dict:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain)
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    return env


def _read(d: pathlib.Path):
    with open(d / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) if x else np.nan for x in r] for r in rows[1:]])


def test_an_external_controller_flies_the_node_in_lockstep(tmp_path):
    """The example PD controller in its own process flies hover_swing through ROS in lockstep;
    its trajectory is the in-process one's within 1e-12 (the frame conversions and the
    quaternion round trip cost round-off only: measured 1e-16), and the node writes the CLI's
    directory."""
    pytest.importorskip("rclpy")
    env = _env(100 + os.getpid() % 100)
    # An independent subscriber, a process of its own: every odometry the node publishes, by
    # stamp, into a JSON file once the node has been quiet for 2 s.
    listener_script = tmp_path / "listener.py"
    listener_script.write_text(LISTENER)
    heard_file = tmp_path / "heard.json"
    listener = subprocess.Popen(
        [sys.executable, str(listener_script), str(heard_file)],
        env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    time.sleep(1.0)
    node = subprocess.Popen(
        [sys.executable, "-m", "uosl.ros", str(SCENARIO), "--plant", "analytic", "--lockstep",
         "--subscribers", "2", "--timeout", "30", "--set", "duration=1.0",
         "--out", str(tmp_path / "ros")],
        env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    ctrl = subprocess.run(
        [sys.executable, str(ROOT / "python" / "examples" / "ros_pd_controller.py"), str(SCENARIO),
         "--timeout", "3"],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    out, _ = node.communicate(timeout=120)
    listened, _ = listener.communicate(timeout=60)
    assert node.returncode == 0, out
    heard = {
        round(t, 9): (np.array(p), np.array(q))
        for t, p, q in json.loads(heard_file.read_text())
    }
    assert "flew 1001 control periods" in ctrl.stdout, ctrl.stdout + ctrl.stderr
    # The published odometry is the CSV's state at its stamps, after the frame conversion.
    h, rows = _read(tmp_path / "ros")
    cols = [h.index(c) for c in ["x_q", "y_q", "z_q", "phi", "theta", "psi"]]
    rates = [h.index(c) for c in ["x_q_dot", "y_q_dot", "z_q_dot", "phi_dot", "theta_dot", "psi_dot"]]
    matched = 0
    for r in rows:
        t = round(r[0], 9)
        if t not in heard:
            continue
        q = np.r_[r[cols], 0.0, 0.0]
        qd = np.r_[r[rates], 0.0, 0.0]
        want = uosl.frames.odometry_enu(q, qd)
        position, orientation = heard[t]
        assert np.max(np.abs(position - want["position"])) <= 1e-12, t
        assert np.max(np.abs(orientation - want["orientation"])) <= 1e-12, t
        matched += 1
    assert matched >= 95, f"{matched} of {len(rows)} samples heard: {listened}"

    sys.path.insert(0, str(ROOT / "python" / "examples"))
    from pd_controller import make_pd_controller

    sc = uosl.load_scenario(SCENARIO, set={"duration": 1.0})
    sim = uosl.Simulator(sc, plant="analytic", record=True)
    pd = make_pd_controller(sc)
    ref = sim.reference
    for _ in range(1000):
        sim.step(rotor_thrusts=[float(x) for x in pd(sim.estimate, ref, sim.time)])
    sim.write(tmp_path / "in_process")
    h_ros, ros = _read(tmp_path / "ros")
    h_in, inproc = _read(tmp_path / "in_process")
    assert h_ros == h_in and ros.shape == inproc.shape
    for name in ["x_q", "y_q", "z_q", "phi", "theta", "psi", "alpha", "beta", "f1", "f4"]:
        j = h_in.index(name)
        d = np.max(np.abs(ros[:-1, j] - inproc[:-1, j]))
        assert d <= 1e-12, (name, d)
    assert (tmp_path / "ros" / "manifest.json").is_file()


def test_no_command_in_lockstep_is_a_clear_error_and_the_output_stays_whole(tmp_path):
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 37) % 100)
    r = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(SCENARIO), "--plant", "analytic", "--lockstep",
         "--timeout", "1", "--set", "duration=0.5", "--out", str(tmp_path / "ros")],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=60,
    )
    assert r.returncode == 3, r.stdout + r.stderr
    assert "no subscriber within 1.0 s" in (r.stdout + r.stderr)
    assert (tmp_path / "ros" / "manifest.json").is_file()
    assert (tmp_path / "ros" / "trajectory.csv").is_file()


def test_topics_and_remaps_are_checked_by_name():
    names = topics(2)
    assert names["cmd1"] == "/uosl/vehicle1/cmd" and names["clock"] == "/clock"
    assert len(names) == 3 + 2 * 5
    known = names.values()
    assert unknown_remaps(["--ros-args", "-r", "/uosl/vehicle0/cmd:=/lab/cmd"], known) == []
    assert unknown_remaps(["--ros-args", "-r", "__node:=sim", "-r", "__ns:=/a"], known) == []
    assert unknown_remaps(["--ros-args", "--remap", "uosl:/uosl/load/odom:=/x"], known) == []
    assert unknown_remaps(["--ros-args", "-r", "other:/not/ours:=/x"], known) == []
    assert unknown_remaps(["--ros-args", "-r", "/uosl/vehicle2/cmd:=/x"], known) == [
        "/uosl/vehicle2/cmd:=/x"
    ]
    assert unknown_remaps(["--ros-args", "-r", "uosl:/uosl/cmd:=/x"], known) == ["uosl:/uosl/cmd:=/x"]
    np.testing.assert_array_equal(uosl.frames.ned_to_enu_size([1.0, 2.0, 3.0]), [2.0, 1.0, 3.0])


def test_the_scenarios_own_controllers_fly_it_as_the_cli_does(tmp_path):
    """A builtin Simulator, flown without a commanded position, is `uosl simulate`'s run: the
    same CSV and metrics, byte for byte (the position loop it carries passes a reference
    without a position through unchanged), with the .rrd and the figures the scenario asks for."""
    sets = {"duration": 2.0, "record.rrd": True, "record.plots": True}
    sc = uosl.load_scenario(SCENARIO, set=sets)
    sim = uosl.Simulator(sc, plant="analytic", builtin=True, record=True)
    with pytest.raises(ValueError, match="fly"):
        sim.step(rotor_thrusts=[1.0] * 4)
    steps = round(sc.duration / sc.dt)
    sim.fly(steps // 2)
    sim.fly(steps - steps // 2)
    sim.write(tmp_path / "py")
    cli = subprocess.run(
        [UOSL_BIN, "simulate", str(SCENARIO), "--plant", "analytic", "--quiet", "--out",
         str(tmp_path / "cli"), *[f"--set={k}={str(v).lower()}" for k, v in sets.items()]],
        capture_output=True, text=True,
    )
    assert cli.returncode == 0, cli.stderr
    for f in ["trajectory.csv", "metrics.json"]:
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f
    assert (tmp_path / "py" / "run.rrd").stat().st_size > 100_000
    assert (tmp_path / "py" / "plots" / "swing.png").is_file()
    with pytest.raises(ValueError, match="written"):
        sim.fly(1)
    fresh = uosl.Simulator(sc, plant="analytic", builtin=True)
    with pytest.raises(ValueError, match="pass the run's end at step 2000"):
        fresh.fly(2001)


def test_a_commanded_load_position_is_flown_to_and_held():
    """flight_L012 (E3) follows a velocity reference; a commanded load position replaces it and
    the controllers' position loop brings the load there and holds it at rest. Without a
    disturbance the P loop over the velocity loop leaves no steady error: the error decays
    (about e^(-0.33 t) here: 4.3 cm at 8 s, 6 mm at 14 s) to within 1 mm and 1 mm/s at 24 s
    (measured 0.17 mm, 0.10 mm/s)."""
    sc = uosl.load_scenario(ROOT / "assets" / "scenarios" / "flight_L012.toml", set={"duration": 24.0})
    sim = uosl.Simulator(sc, plant="analytic", builtin=True)
    start = sim.state["load_position"].copy()
    target = start + np.array([1.0, -0.5, -0.3])
    with pytest.raises(ValueError, match=r"load_position\[1\]: not a finite"):
        sim.fly(1, load_position=[0.0, float("nan"), 0.0])
    sim.fly(2000, load_position=list(target))
    assert sim.reference["load_position"] == pytest.approx(list(target))
    assert np.allclose(sim.reference["load_velocity"], 0.0)
    sim.fly(6000)
    at_8s = np.linalg.norm(sim.state["load_position"] - target)
    sim.fly(16000)
    s = sim.state
    error = np.linalg.norm(s["load_position"] - target)
    assert error < 1e-3 and error < at_8s / 20.0, (at_8s, error)
    assert np.linalg.norm(s["load_velocity"]) < 1e-3


COMMANDER = """
import json, sys, time
import rclpy
from rclpy.parameter import Parameter
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray
from uosl.ros import answer_layout
out, n, values = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3])
bad_first = sys.argv[4:] == ["bad-first"]  # a NaN command before each good one
rclpy.init()
# On sim time: this node's clock follows the uosl node's /clock.
node = rclpy.create_node("uosl_test_commander",
                         parameter_overrides=[Parameter("use_sim_time", value=True)])
cmds = [node.create_publisher(Float64MultiArray, f"/uosl/vehicle{i}/cmd", 10) for i in range(n)]
heard = {i: [] for i in range(n)}
imus = {i: [] for i in range(n)}
def on_odom(m, i):
    t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    if heard[i] and heard[i][-1][0] == t:
        return  # the same state again while the node waits: answered already
    while cmds[i].get_subscription_count() == 0:
        time.sleep(0.001)
    if bad_first:
        b = Float64MultiArray()
        b.data = [float("nan")] + [float(x) for x in values[i][1:]]
        answer_layout(b.layout, m.header.stamp)
        cmds[i].publish(b)
    c = Float64MultiArray()
    c.data = [float(x) for x in values[i]]
    answer_layout(c.layout, m.header.stamp)
    cmds[i].publish(c)
    p, q = m.pose.pose.position, m.pose.pose.orientation
    heard[i].append((t, [p.x, p.y, p.z], [q.x, q.y, q.z, q.w]))
def on_imu(m, i):
    t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    q, w, f = m.orientation, m.angular_velocity, m.linear_acceleration
    imus[i].append((t, [q.x, q.y, q.z, q.w], [w.x, w.y, w.z], [f.x, f.y, f.z]))
for i in range(n):
    node.create_subscription(Odometry, f"/uosl/vehicle{i}/odom", lambda m, i=i: on_odom(m, i), 10)
    node.create_subscription(Imu, f"/uosl/vehicle{i}/imu", lambda m, i=i: on_imu(m, i), 1000)
start = last = time.monotonic()
count = 0
while time.monotonic() - start < 90.0 and (count == 0 and time.monotonic() - start < 60.0
                                           or time.monotonic() - last < 2.0):
    rclpy.spin_once(node, timeout_sec=0.05)
    total = sum(len(h) for h in heard.values())
    if total != count:
        count, last = total, time.monotonic()
json.dump({"odom": heard, "imu": imus, "clock_ns": node.get_clock().now().nanoseconds},
          open(out, "w"))
"""


def _commander(tmp_path, env, n, values, *extra):
    script = tmp_path / "commander.py"
    script.write_text(COMMANDER)
    out = tmp_path / "commanded.json"
    proc = subprocess.Popen(
        [sys.executable, str(script), str(out), str(n), json.dumps(values), *extra],
        env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    return proc, out


def test_a_load_position_over_ros_is_the_in_process_flight(tmp_path):
    """A controller process sends a load position (ENU) for every state in lockstep; the node's
    own controllers fly it, bit for bit as `Simulator(builtin=True).fly` with that position in
    NED. `ros_echo` (the `ros2 topic echo` of docs/ros.md 6) hears the markers meanwhile."""
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 11) % 100)
    sc = uosl.load_scenario(SCENARIO, set={"duration": 1.0})
    start = uosl.Simulator(sc).state["load_position"]
    target_ned = start + np.array([0.3, -0.2, -0.1])
    target_enu = uosl.frames.ned_to_enu(target_ned)
    echo = subprocess.Popen(
        [sys.executable, "-m", "uosl.ros_echo", "/uosl/markers", "--count", "2", "--timeout", "60"],
        env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    commander, _ = _commander(tmp_path, env, 1, [list(target_enu)])
    node = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(SCENARIO), "--plant", "analytic", "--lockstep",
         "--command", "load_position", "--timeout", "30", "--set", "duration=1.0",
         "--out", str(tmp_path / "ros"), "--rrd", str(tmp_path / "node.rrd")],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert node.returncode == 0, node.stdout + node.stderr
    commander.communicate(timeout=120)
    echoed, _ = echo.communicate(timeout=60)
    assert echo.returncode == 0, echoed
    assert "ns: vehicle0" in echoed and "ns: load" in echoed and echoed.count("---") == 2
    sim = uosl.Simulator(sc, plant="analytic", builtin=True, record=True)
    sim.fly(round(sc.duration / sc.dt), load_position=list(target_ned))
    sim.write(tmp_path / "in_process")
    # --rrd FILE, as uosl simulate's: the recording there, not in the directory.
    assert (tmp_path / "node.rrd").stat().st_size > 100_000
    assert not (tmp_path / "ros" / "run.rrd").exists()
    ros = (tmp_path / "ros" / "trajectory.csv").read_bytes()
    assert ros == (tmp_path / "in_process" / "trajectory.csv").read_bytes()
    # And the command was flown: against the scenario's own flight (its swing damped in place),
    # the load went toward the target.
    free = uosl.Simulator(sc, plant="analytic", builtin=True)
    free.fly(round(sc.duration / sc.dt))
    toward = target_ned - start
    gained = np.dot(sim.state["load_position"] - free.state["load_position"], toward)
    assert gained / np.linalg.norm(toward) > 0.02, gained  # measured 4.8 cm in the 1 s


def test_a_team_flies_over_ros_with_topics_per_vehicle(tmp_path):
    """team_line's two vehicles, each commanded on its own /uosl/vehicle<i>/cmd with its hover
    thrusts by a controller process in lockstep: what each vehicle's odometry says at every
    stamp is the in-process team stepped with the same thrusts (1e-12: the frame conversion's
    round-off), and the node's --out directory (with its .rrd) is the in-process recording's,
    the CSV byte for byte."""
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 53) % 100)
    team = ROOT / "assets" / "scenarios" / "team_line.toml"
    sets = {"duration": 0.5, "record.rrd": True}
    sc = uosl.load_scenario(team, set=sets)
    sim = uosl.Simulator(sc, plant="analytic", record=True)
    hover = sim.team_rotor_thrusts.tolist()
    commander, heard_file = _commander(tmp_path, env, 2, hover)
    node = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(team), "--plant", "analytic", "--lockstep",
         "--timeout", "30", "--set", "duration=0.5", "--set", "record.rrd=true",
         "--out", str(tmp_path / "ros")],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert node.returncode == 0, node.stdout + node.stderr
    commander.communicate(timeout=120)
    heard_all = json.loads(heard_file.read_text())
    heard = heard_all["odom"]
    # The commander ran on sim time: its clock is the node's last /clock, the run's end.
    assert abs(heard_all["clock_ns"] * 1e-9 - sc.duration) <= 0.05, heard_all["clock_ns"]
    rate_hz = sc.rate_hz or 1.0 / sc.dt
    every = round(1.0 / (rate_hz * sc.dt))
    periods = round(sc.duration / sc.dt) // every
    assert [len(heard[str(i)]) for i in range(2)] == [periods + 1] * 2
    for k in range(periods + 1):
        s = sim.state
        for i in range(2):
            t, p, q = heard[str(i)][k]
            assert abs(t - sim.time) < 1e-9
            want = uosl.frames.odometry_enu(s["q"][i], s["qdot"][i])
            assert np.max(np.abs(np.array(p) - want["position"])) <= 1e-12, (k, i)
            assert np.max(np.abs(np.array(q) - want["orientation"])) <= 1e-12, (k, i)
        if k < periods:
            for _ in range(every):
                sim.step(rotor_thrusts=hover)
    sim.write(tmp_path / "in_process")
    for d in ["ros", "in_process"]:
        assert (tmp_path / d / "run.rrd").stat().st_size > 10_000, d
        assert json.loads((tmp_path / d / "metrics.json").read_text())["vehicles"] == 2
    csv_ros = (tmp_path / "ros" / "trajectory.csv").read_bytes()
    assert csv_ros == (tmp_path / "in_process" / "trajectory.csv").read_bytes()
    assert b"v1_x_q" in csv_ros.split(b"\n")[0]


def test_the_imu_is_the_sensor_stage(tmp_path):
    """gust_step has noisy, delayed sensors: the published IMU's orientation and angular
    velocity are the Simulator's estimate at each stamp (the one the controllers see), in ENU
    and FLU, within 1e-12, and not the true state (0.1° of attitude noise, 0.5°/s of rate
    noise)."""
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 89) % 100)
    gust = ROOT / "assets" / "scenarios" / "gust_step.toml"
    sets = {"duration": 0.3}
    sc = uosl.load_scenario(gust, set=sets)
    hold_ned = uosl.Simulator(sc).state["load_position"]
    commander, heard_file = _commander(tmp_path, env, 1, [list(uosl.frames.ned_to_enu(hold_ned))])
    node = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(gust), "--plant", "analytic", "--lockstep",
         "--command", "load_position", "--timeout", "30", "--set", "duration=0.3"],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert node.returncode == 0, node.stdout + node.stderr
    commander.communicate(timeout=120)
    imus = {round(t, 9): (np.array(q), np.array(w)) for t, q, w, _ in json.loads(heard_file.read_text())["imu"]["0"]}
    sim = uosl.Simulator(sc, plant="analytic", builtin=True)
    rate_hz = sc.rate_hz or 1.0 / sc.dt
    every = round(1.0 / (rate_hz * sc.dt))
    periods = round(sc.duration / sc.dt) // every
    noise = []
    for k in range(periods):
        e, s = sim.estimate, sim.state
        q, w = imus[round(sim.time, 9)]
        want = uosl.frames.odometry_enu(np.r_[np.zeros(3), e["attitude"], np.zeros(2)],
                                        np.r_[np.zeros(3), e["attitude_rates"], np.zeros(2)])
        assert np.max(np.abs(q - want["orientation"])) <= 1e-12, k
        assert np.max(np.abs(w - want["angular"])) <= 1e-12, k
        truth = uosl.frames.odometry_enu(s["q"], s["qdot"])
        noise.append(np.max(np.abs(w - truth["angular"])))
        sim.fly(every, load_position=list(hold_ned) if k == 0 else None)
    assert max(noise) > 1e-3, max(noise)


def test_the_markers_draw_the_ground_and_the_obstacles():
    """pickup's ground and its platform (NED centre [3.88, 0, -0.25], 1 × 1 × 0.5 m) are in the
    marker array, in ENU: the platform's centre at x = 0, y = 3.88, z = 0.25."""
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 97) % 100)
    pickup = ROOT / "assets" / "scenarios" / "pickup.toml"
    echo = subprocess.Popen(
        [sys.executable, "-m", "uosl.ros_echo", "/uosl/markers", "--count", "1", "--timeout", "60"],
        env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    node = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(pickup), "--plant", "analytic", "--rate", "1.0",
         "--command", "load_position", "--set", "duration=4.0"],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert node.returncode == 0, node.stdout + node.stderr
    echoed, _ = echo.communicate(timeout=60)
    assert echo.returncode == 0, echoed
    assert "ns: ground" in echoed, echoed
    platform = echoed[echoed.index("ns: obstacles"):]
    position = platform[platform.index("position:"):platform.index("orientation:")]
    assert "x: 0.0" in position and "y: 3.88" in position and "z: 0.25" in position, position
    scale = platform[platform.index("scale:"):platform.index("color:")]
    assert "x: 1.0" in scale and "y: 1.0" in scale and "z: 0.5" in scale, scale


def _specific_force_flu(sim, thrusts, steps, m_q):
    """``steps`` plant steps of ``sim`` with ``thrusts``, and the UAV's specific force over them
    by Newton's law (the mean of each step's trapezoid of the thrust's direction and the plant's
    mean cable pull over the step), in FLU at the end."""
    up = np.array([0.0, 0.0, -sum(thrusts)])
    total = np.zeros(3)
    for _ in range(steps):
        r0 = uosl.frames.rotation_from_euler(*sim.state["q"][3:6])
        sim.step(rotor_thrusts=thrusts)
        r1 = uosl.frames.rotation_from_euler(*sim.state["q"][3:6])
        total += (0.5 * (r0 + r1) @ up - sim.state["cable_force"]) / m_q
    return uosl.frames.frd_to_flu(r1.T @ (total / steps))


def test_a_refused_command_is_logged_and_the_last_valid_one_holds(tmp_path):
    """Each state is answered first with a NaN, then with the good thrusts: every NaN is
    refused with a warning naming cmd.data[0], and the run is the one the good thrusts alone
    fly (the in-process Simulator's, byte for byte)."""
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 67) % 100)
    sc = uosl.load_scenario(SCENARIO, set={"duration": 0.2})
    good = [sc.vehicle["hover_rotor_thrust"] * f for f in (1.01, 0.99, 1.0, 1.0)]
    commander, heard_file = _commander(tmp_path, env, 1, [good], "bad-first")
    node = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(SCENARIO), "--plant", "analytic", "--lockstep",
         "--timeout", "30", "--set", "duration=0.2", "--out", str(tmp_path / "ros")],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    commander.communicate(timeout=120)
    assert node.returncode == 0, node.stdout + node.stderr
    refused = node.stderr.count(
        "/uosl/vehicle0/cmd: refused: cmd.data[0]: not a finite number; the last valid command holds"
    )
    assert refused == 200, node.stderr[-2000:]
    sim = uosl.Simulator(sc, plant="analytic", record=True)
    # The IMU's specific force against Newton's law for the UAV, an independent closed form:
    # f = (thrust + cable pull) / m_q, its mean over each period (the thrust's direction by the
    # trapezoid of the period's two ends, the cable's pull as the plant's mean over the step),
    # in the body frame at the period's end as the node rotates it. Measured within 5.7e-6
    # m/s²; 1e-4 m/s² is 1e-5 g.
    imus = {round(t, 9): np.array(f) for t, _, _, f in json.loads(heard_file.read_text())["imu"]["0"]}
    m_q = sc.vehicle["uav_mass"]
    worst = 0.0
    for k in range(200):
        want = _specific_force_flu(sim, good, 1, m_q)
        if k > 0:  # the first state has no interval before it
            worst = max(worst, np.max(np.abs(imus[round(sim.time, 9)] - want)))
    assert worst < 1e-4, worst
    sim.write(tmp_path / "in_process")
    ros = (tmp_path / "ros" / "trajectory.csv").read_bytes()
    assert ros == (tmp_path / "in_process" / "trajectory.csv").read_bytes()


def test_the_free_running_imu_averages_over_its_publish_period(tmp_path):
    """Free-running, the state goes out every 10 ms of sim time (10 control periods): the IMU's
    specific force is the mean over those 10 ms, by Newton's law as above, within 1e-4 m/s² at
    every stamp a subscriber heard (measured 3.7e-5 at 1 s, growing with the open-loop hover's
    drift from 5e-6 at the start: the closed form's trapezoids; dividing by the control period
    instead would be 10 times the acceleration off)."""
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 83) % 100)
    sc = uosl.load_scenario(SCENARIO, set={"duration": 1.0})
    hover = [sc.vehicle["hover_rotor_thrust"]] * 4
    commander, heard_file = _commander(tmp_path, env, 1, [hover])
    time.sleep(1.0)
    node = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(SCENARIO), "--plant", "analytic", "--rate", "1.0",
         "--set", "duration=1.0"],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    assert node.returncode == 0, node.stdout + node.stderr
    commander.communicate(timeout=120)
    imus = {round(t, 9): np.array(f) for t, _, _, f in json.loads(heard_file.read_text())["imu"]["0"]}
    sim = uosl.Simulator(sc, plant="analytic")
    m_q = sc.vehicle["uav_mass"]
    worst, matched = 0.0, 0
    for _ in range(100):
        want = _specific_force_flu(sim, hover, 10, m_q)
        heard = imus.get(round(sim.time, 9))
        if heard is not None:
            worst = max(worst, np.max(np.abs(heard - want)))
            matched += 1
    assert matched >= 50, matched
    assert worst < 1e-4, worst


def test_a_run_that_diverges_is_an_error_and_writes_nothing(tmp_path):
    """Rotors 1 and 3 at full thrust, 2 and 4 off, flip hover_swing's UAV: the analytic plant
    leaves its domain at 0.416 s (pitch past -90°). The node says so and exits 1, and writes no
    output directory, as `uosl simulate` writes none for a run that diverged."""
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 61) % 100)
    top = uosl.load_scenario(SCENARIO).vehicle["max_rotor_thrust"]
    commander, _ = _commander(tmp_path, env, 1, [[top, 0.0, top, 0.0]])
    node = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(SCENARIO), "--plant", "analytic", "--lockstep",
         "--timeout", "30", "--out", str(tmp_path / "ros")],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=120,
    )
    commander.communicate(timeout=120)
    assert node.returncode == 1, node.stdout + node.stderr
    assert "left the model's domain at t = 0.4160 s" in node.stderr, node.stderr
    assert not (tmp_path / "ros").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (["--ros-args", "-r", "/uosl/vehicle3/cmd:=/x"], "has no topic '/uosl/vehicle3/cmd'"),
        (["--ros-args", "-p", "command:=thrust"], "parameter command: 'thrust' is not one of"),
        (["--command", "thrust"], "argument --command: invalid choice: 'thrust'"),
        (["--set", "duration=-1"], "duration"),
        (["--rrd", "/tmp/x.rrd"], "--rrd /tmp/x.rrd: the node writes its recordings with --out"),
        (["--out", str(ROOT / "python")], "was not written by uosl (it has no manifest.json)"),
    ],
)
def test_a_bad_start_is_a_named_error(tmp_path, args, words):
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 71) % 100)
    r = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(SCENARIO), "--plant", "analytic", *args],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=60,
    )
    assert r.returncode == 2, r.stdout + r.stderr
    assert words in r.stderr, r.stderr


def test_a_team_takes_no_load_position_and_no_unknown_vehicle():
    pytest.importorskip("rclpy")
    env = _env(100 + (os.getpid() + 79) % 100)
    team = ROOT / "assets" / "scenarios" / "team_line.toml"
    r = subprocess.run(
        [sys.executable, "-m", "uosl.ros", str(team), "--command", "load_position"],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=60,
    )
    assert r.returncode == 2 and "a team's controllers" in r.stderr, r.stderr
    sim = uosl.Simulator(uosl.load_scenario(team))
    with pytest.raises(ValueError, match="vehicle: 2 is not one of the team's 2"):
        sim.mix(10.0, [0.0, 0.0, 0.0], 2)
    one = uosl.Simulator(uosl.load_scenario(SCENARIO))
    f = one.mix(20.0, [0.01, -0.02, 0.003])
    assert sum(f) == pytest.approx(20.0)
