"""The Python API against the CLI and the Rust library (run by scripts/python-tests.sh)."""

import csv
import json
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import uosl

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "assets" / "scenarios"
UOSL_BIN = os.environ.get("UOSL_BIN", str(ROOT / "target" / "release" / "uosl"))


def test_bad_scenarios_are_config_errors(tmp_path):
    with pytest.raises(uosl.ConfigError) as e:
        uosl.load_scenario(SCENARIOS / "hover_swing.toml", set={"controller.gains.k_xi_p": [1, -1, 1]})
    assert "hover_swing.toml" in str(e.value) and "controller.gains.k_xi_p" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(uosl.ConfigError):
        uosl.load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 3\n")
    with pytest.raises(uosl.ConfigError):
        uosl.load_scenario(bad)


def test_simulate_matches_the_cli_bit_for_bit(tmp_path):
    sc = uosl.load_scenario(SCENARIOS / "hover_swing.toml", set={"plant.kind": "analytic"})
    assert sc.plant == "analytic" and sc.duration == 6.0
    r = uosl.simulate(sc)
    cli = tmp_path / "cli"
    subprocess.run(
        [UOSL_BIN, "-q", "simulate", str(SCENARIOS / "hover_swing.toml"),
         "--plant", "analytic", "--set", "record.plots=false", "--out", str(cli)],
        check=True,
    )
    with open(cli / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(r.trajectory["t"])
    for name in ["t", "x_q", "alpha", "beta", "xp_y_dot", "tension", "f1", "phi_d"]:
        want = np.array([float(row[name]) for row in rows])
        assert np.array_equal(want, r.trajectory[name]), name
    m = json.loads((cli / "metrics.json").read_text())
    assert m["swing_rms_beta_deg"] == r.metrics["swing_rms_beta_deg"]


def test_simulate_writes_the_cli_files(tmp_path):
    sc = uosl.load_scenario(SCENARIOS / "hover_trim.toml", set={"plant.kind": "analytic"})
    uosl.simulate(sc, out=tmp_path / "o")
    assert (tmp_path / "o" / "trajectory.csv").is_file()
    assert (tmp_path / "o" / "metrics.json").is_file()


def test_simulator_steps_the_plant():
    sc = uosl.load_scenario(SCENARIOS / "hover_trim.toml")
    sim = uosl.Simulator(sc, plant="analytic")
    s0 = sim.state
    assert s0["q"].shape == (8,) and s0["qdot"].shape == (8,)
    # Zero thrust: everything falls at g for 0.1 s (no drag in hover_trim).
    for _ in range(100):
        sim.step([0.0, 0.0, 0.0, 0.0])
    assert abs(sim.time - 0.1) < 1e-12
    s = sim.state
    dz = s["q"][2] - s0["q"][2]
    assert abs(dz - 0.5 * 9.81 * 0.1**2) < 1e-9, dz
    sim.reset()
    assert sim.time == 0.0 and np.array_equal(sim.state["q"], s0["q"])
    with pytest.raises(uosl.SimulationError):
        sim.step([float("nan")] * 4)


def test_a_python_controller_flies_in_the_loop():
    """A Python callable that calls the built-in proposed controller reproduces the built-in
    run exactly (the estimate, the reference and the thrusts cross the boundary as float64)."""
    sc = uosl.load_scenario(SCENARIOS / "hover_swing.toml", set={"plant.kind": "analytic"})
    builtin = uosl.simulate(sc)
    inner = uosl.BuiltinController(sc, "proposed")
    calls = []

    def controller(estimate, reference, t):
        calls.append(t)
        return inner(estimate, reference, t)

    mine = uosl.simulate(sc, controller=controller)
    assert len(calls) == 6001 or len(calls) == 6000
    for name in ["x_q", "z_q", "alpha", "beta", "phi", "f1", "f4"]:
        d = np.max(np.abs(mine.trajectory[name] - builtin.trajectory[name]))
        assert d <= 1e-12, (name, d)


def test_a_python_controller_error_is_raised():
    sc = uosl.load_scenario(SCENARIOS / "hover_swing.toml", set={"plant.kind": "analytic"})

    def broken(estimate, reference, t):
        if t > 0.5:
            raise KeyError("my bug")
        return [3.4, 3.4, 3.4, 3.4]

    with pytest.raises(KeyError, match="my bug"):
        uosl.simulate(sc, controller=broken)


def test_simulator_takes_a_wrench():
    """Collective thrust and body torque through the exact mixer: a pure collective is the
    same input as four equal rotor thrusts (bit for bit), and a roll torque rolls right."""
    sc = uosl.load_scenario(SCENARIOS / "hover_trim.toml")
    a = uosl.Simulator(sc, plant="analytic")
    b = uosl.Simulator(sc, plant="analytic")
    m = (1.32 + 0.066) * 9.81
    for _ in range(200):
        a.step(collective=m, body_torque=[0.0, 0.0, 0.0])
        b.step([m / 4] * 4)
    assert np.array_equal(a.state["q"], b.state["q"])
    c = uosl.Simulator(sc, plant="analytic")
    for _ in range(100):
        c.step(collective=m, body_torque=[0.01, 0.0, 0.0])
    assert c.state["qdot"][3] - b.state["qdot"][3] > 0.01
    with pytest.raises(ValueError):
        a.step([1, 1, 1, 1], collective=3.0)


class PythonPid:
    """The built-in cascaded PID (controllers/src/baselines/pid.rs, docs/baselines.md 4) written
    again in Python from its equations, not calling it: velocity PI on the point mass, the
    thrust constraint, the attitude inversion at the measured yaw, attitude P to body rates,
    body-rate P with the gyroscopic term, the exact mixer inverse. The unsaturated mixer only:
    a thrust outside [0, F_max] stops the test."""

    GAINS = dict(velocity_p=[1.4, 1.4, 4.0], velocity_i=[0.1, 0.1, 0.4],
                 rate_p=[27.2, 27.2, 10.4])

    def __init__(self, vehicle, dt, max_collective, min_collective, max_tilt_deg):
        self.v, self.dt = vehicle, dt
        self.f_up, self.f_min, self.tilt = max_collective, min_collective, math.radians(max_tilt_deg)
        kr = self.GAINS["rate_p"]
        # attitude_p = (ω_n² + 1) / k_rate per axis (pid.rs PidGains::default)
        wn = [13.6, 13.6, 5.2]
        self.ka = [(w * w + 1.0) / k for w, k in zip(wn, kr)]
        self.integral = [0.0, 0.0, 0.0]

    def __call__(self, e, r, t):
        v, g = self.v, self.GAINS
        m = v["uav_mass"] + v["load_mass"]
        err = [r["load_velocity"][k] - e["uav_velocity"][k] for k in range(3)]
        accel = [r["load_acceleration"][k] + g["velocity_p"][k] * err[k]
                 + g["velocity_i"][k] * self.integral[k] for k in range(3)]
        f = [accel[0] * m, accel[1] * m, (accel[2] - v["gravity"]) * m]
        # Thrust constraint (docs/controller.md 3 step 7)
        limited = False
        if f[2] > -self.f_min:
            f[2], limited = -self.f_min, True
        if f[2] < -self.f_up:
            f, limited = [0.0, 0.0, -self.f_up], True
        elif math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2) > self.f_up:
            h = math.sqrt(self.f_up * self.f_up - f[2] * f[2]) / math.sqrt(f[0] ** 2 + f[1] ** 2)
            f, limited = [h * f[0], h * f[1], f[2]], True
        # Attitude from the thrust vector at the measured yaw (step 8)
        psi = e["attitude"][2]
        sp, cp = math.sin(psi), math.cos(psi)
        ux, uy = cp * f[0] + sp * f[1], -sp * f[0] + cp * f[1]
        theta = math.atan(ux / f[2])
        phi = -math.atan(uy * math.cos(theta) / f[2])
        if abs(phi) > self.tilt or abs(theta) > self.tilt:
            phi, theta = max(-self.tilt, min(self.tilt, phi)), max(-self.tilt, min(self.tilt, theta))
            limited = True
        collective = f[2] / (math.cos(phi) * math.cos(theta))
        if not limited:
            self.integral = [self.integral[k] + err[k] * self.dt for k in range(3)]
        # Attitude P to body rates through R_v, body-rate P with ω × Iω
        eta_d = [phi, theta, r["yaw"]]
        a = e["attitude"]
        ea = [eta_d[k] - a[k] for k in range(3)]
        ea[2] = ea[2] - 2 * math.pi * math.floor((ea[2] + math.pi) / (2 * math.pi))
        sf, cf, st, ct = math.sin(a[0]), math.cos(a[0]), math.sin(a[1]), math.cos(a[1])
        rv = [[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]]
        mul = lambda M, x: [M[i][0] * x[0] + M[i][1] * x[1] + M[i][2] * x[2] for i in range(3)]
        w_d = mul(rv, [self.ka[k] * ea[k] for k in range(3)])
        w = mul(rv, e["attitude_rates"])
        inertia = v["uav_inertia"]
        iw = [inertia[k] * w[k] for k in range(3)]
        cross = [w[1] * iw[2] - w[2] * iw[1], w[2] * iw[0] - w[0] * iw[2], w[0] * iw[1] - w[1] * iw[0]]
        tau = [inertia[k] * (g["rate_p"][k] * (w_d[k] - w[k])) + cross[k] for k in range(3)]
        # Exact mixer inverse (docs/controller.md 3 step 15)
        arm = v["arm_length"] / math.sqrt(2.0)
        fc, tx, ty = -collective / 4.0, tau[0] / (4.0 * arm), tau[1] / (4.0 * arm)
        tz = tau[2] / (4.0 * v["torque_ratio"])
        thrusts = [fc - tx + ty + tz, fc + tx - ty + tz, fc + tx + ty - tz, fc - tx - ty - tz]
        assert all(0.0 <= x <= v["max_rotor_thrust"] for x in thrusts), (t, thrusts)
        return thrusts


def test_a_python_pid_written_out_flies_the_built_in_pid_s_trajectory():
    """A controller written in Python from the PID baseline's equations (not calling it) flies
    the built-in PID's trajectory to 1e-12, on both plants: the estimate, the reference and the
    thrusts cross the boundary unchanged, at the controller's rate and instants."""
    limits = {"controller.max_collective": 25.0, "controller.min_collective": 0.5,
              "controller.max_tilt_deg": 35.0}
    for plant in ["analytic", "rapier"]:
        sc = uosl.load_scenario(SCENARIOS / "hover_swing.toml",
                                set={"plant.kind": plant, "controller.kind": "pid", **limits})
        builtin = uosl.simulate(sc)
        mine = uosl.simulate(sc, controller=PythonPid(
            sc.vehicle, 1.0 / sc.rate_hz, 25.0, 0.5, 35.0))
        assert len(mine.trajectory["t"]) == len(builtin.trajectory["t"])
        moved = np.max(np.abs(builtin.trajectory["beta"] - builtin.trajectory["beta"][0]))
        assert moved > 0.05, "the run exercises the loops"
        for name in ["x_q", "y_q", "z_q", "alpha", "beta", "phi", "theta", "psi",
                     "f1", "f2", "f3", "f4"]:
            d = np.max(np.abs(mine.trajectory[name] - builtin.trajectory[name]))
            assert d <= 1e-12, (plant, name, d)


def test_simulate_out_is_the_cli_s_whole_directory(tmp_path):
    """`out=` writes as the CLI does: as a whole with its manifest, refusing a directory uosl did
    not write (and leaving it as it was), and a run with a Python controller is not silently
    left unwritten."""
    sc = uosl.load_scenario(SCENARIOS / "hover_trim.toml", set={"plant.kind": "analytic",
                                                               "duration": 0.1})
    out = tmp_path / "o"
    uosl.simulate(sc, out=out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert {f for f, _ in manifest["files"]} >= {"trajectory.csv", "metrics.json"}
    uosl.simulate(sc, out=out)  # an earlier complete output is replaced as a whole
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    with pytest.raises(uosl.ConfigError, match="not written by uosl"):
        uosl.simulate(sc, out=mine)
    assert (mine / "notes.txt").read_text() == "keep me" and not (mine / "trajectory.csv").exists()
    with pytest.raises(ValueError, match="out"):
        uosl.simulate(sc, controller=lambda e, r, t: [3.4] * 4, out=tmp_path / "py")


def test_every_batch_entry_point_is_bounded():
    sc = uosl.load_scenario(SCENARIOS / "hover_swing.toml", set={"plant.kind": "analytic"})
    for n in [0, 65_537, 10**9]:
        with pytest.raises(uosl.ConfigError, match="num_envs"):
            uosl._uosl.rust_batch_rate(sc, n, "rotor_thrusts", [3.4] * 4, "analytic", 0.01)
    for seconds in [0.0, -1.0, float("nan"), 1e9]:
        with pytest.raises(ValueError, match="seconds"):
            uosl._uosl.rust_closed_loop_rate(sc, "analytic", seconds)


def test_gymnasium_knows_the_environment_after_a_plain_import():
    code = ("import gymnasium as gym, uosl; env = gym.make('uosl/SlungLoad-v0', plant='analytic');"
            "print(env.reset(seed=0)[0].shape)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True)
    assert out.stdout.strip() == "(23,)", out.stderr


def test_downwash_runs_have_the_wake_columns_and_bad_settings_raise():
    """A run with the merged-jet wake has the wake's mean and turbulent parts at the load
    (adding up to the total), the same as the CLI's; a bad `[downwash]` value is an exception
    naming its field."""
    sc = uosl.load_scenario(SCENARIOS / "downwash_hover.toml",
                            set={"plant.kind": "analytic", "duration": 1.0})
    r = uosl.simulate(sc).trajectory
    total = r["wake_mean_z"] + r["wake_turb_z"]
    assert np.allclose(total, r["wake_z"], rtol=1e-12, atol=1e-12)
    assert r["wake_mean_z"].mean() > 3.0 and r["wake_turb_z"].std() > 0.3
    with pytest.raises(ValueError, match="downwash.length_scale"):
        uosl.load_scenario(SCENARIOS / "downwash_hover.toml", set={"downwash.length_scale": -1})


def test_pickup_runs_report_contact_and_bad_contact_input_raises():
    sc = uosl.load_scenario(SCENARIOS / "pickup.toml")
    lift = {}
    for plant in ("analytic", "rapier"):
        r = uosl.simulate(sc, plant=plant)
        c = r.metrics["contact"]
        assert c["set_down_time_s"] > c["lift_off_time_s"] > 0.0
        assert set(r.trajectory["load_contact"]) <= {0.0, 1.0, 2.0}
        lift[plant] = c["lift_off_time_s"]
    assert abs(lift["analytic"] - lift["rapier"]) <= 5e-3
    with pytest.raises(uosl.ConfigError, match="ground.friction"):
        uosl.load_scenario(SCENARIOS / "pickup.toml", set={"ground.friction": -0.1})
    with pytest.raises(uosl.ConfigError, match="cannot land"):
        uosl.simulate(uosl.load_scenario(SCENARIOS / "landing.toml"), plant="analytic")


def test_model_form_runs_report_the_richer_bodies_and_bad_input_raises():
    # The rigid box on its elastic cable with mass (docs/model_form.md): rapier's trajectory
    # has the load's attitude, the cable's stretch and each segment; the analytic plant flies
    # the paper's model of it and has none of them.
    sc = uosl.load_scenario(SCENARIOS / "model_form.toml", set={"duration": 1.0})
    r = uosl.simulate(sc, plant="rapier")
    t = r.trajectory
    for name in ("load_phi", "load_omega_z", "cable_stretch", "segment0_x", "segment7_z"):
        assert name in t
    assert "segment8_x" not in t
    # The box hangs tilted under its off-centre attachment (atan(3/6) = 26.6 deg at rest).
    assert np.max(np.abs(np.asarray(t["load_theta"]))) > np.radians(10.0)
    a = uosl.simulate(sc, plant="analytic").trajectory
    assert "load_phi" not in a and "segment0_x" not in a
    with pytest.raises(uosl.ConfigError, match="plant.rapier.cable_segments"):
        uosl.load_scenario(SCENARIOS / "model_form.toml", set={"plant.rapier.cable_segments": 0})
    with pytest.raises(uosl.ConfigError, match="vehicle_overrides.cable.stiffness"):
        uosl.load_scenario(SCENARIOS / "model_form.toml", set={"vehicle_overrides.cable.stiffness": -1.0})


def test_a_team_flies_from_python_and_bad_input_raises(tmp_path):
    """A team scenario through uosl.simulate (the CLI's columns and metrics, and its output
    directory) and uosl.Simulator (one row of thrusts per vehicle; held at the team model's
    hover, the team stays put); a wrong action is an exception naming it."""
    sc = uosl.load_scenario(uosl.bundled_scenario("team_line"), set={"duration": 2.0})
    r = uosl.simulate(sc, plant="analytic", out=tmp_path / "team")
    assert r.metrics["vehicles"] == 2 and r.metrics["label"] == "cooperative"
    assert {"xp_x", "v0_x_q", "v1_beta", "v1_tension"} <= set(r.trajectory)
    assert len(r.trajectory["t"]) == 201
    assert (tmp_path / "team" / "trajectory.csv").is_file()
    shares = [s["tension_share"] for s in r.metrics["shares"]]
    assert abs(sum(shares) - 1.0) < 1e-12 and min(shares) > 0.45
    with pytest.raises(ValueError, match="team"):
        uosl.simulate(sc, controller="pid")

    sim = uosl.Simulator(sc, plant="analytic")
    assert sim.vehicles == 2
    start = sim.state
    assert start["q"].shape == (2, 8) and start["cable_force"].shape == (2, 3)
    hover = sim.team_rotor_thrusts
    assert hover.shape == (2, 4)
    for _ in range(500):
        sim.step(rotor_thrusts=hover)
    # The hover is an equilibrium of the team model: 0.5 s later the load has not moved.
    assert np.abs(sim.state["load_position"] - start["load_position"]).max() < 1e-9
    with pytest.raises(ValueError, match="rows"):
        sim.step(rotor_thrusts=[[4.0] * 4])
    with pytest.raises(ValueError, match="not finite"):
        sim.step(rotor_thrusts=[[4.0] * 4, [float("nan")] * 4])
    with pytest.raises(ValueError, match="perfect state"):
        sim.estimate


def test_a_stepped_run_is_written_as_the_cli_writes_it(tmp_path):
    """A run stepped from Python with record=True, flown by the built-in controller through the
    Simulator's estimate and reference, writes the CLI's directory: the same columns and rows,
    the states the CLI's own run has (within 1e-12, as a Python controller in the loop), its
    metrics and manifest; after writing, the run steps no more."""
    sc = uosl.load_scenario(
        SCENARIOS / "hover_swing.toml", set={"plant.kind": "analytic", "duration": 1.0}
    )
    uosl.simulate(sc, out=tmp_path / "cli")
    inner = uosl.BuiltinController(sc, "proposed")
    sim = uosl.Simulator(sc, record=True)
    for _ in range(1000):
        sim.step(rotor_thrusts=inner(sim.estimate, sim.reference, sim.time))
    sim.write(tmp_path / "py")

    def read(d):
        with open(d / "trajectory.csv") as f:
            rows = list(csv.reader(f))
        return rows[0], np.array([[float(x) if x else np.nan for x in r] for r in rows[1:]])

    h_cli, cli = read(tmp_path / "cli")
    h_py, py = read(tmp_path / "py")
    assert h_cli == h_py and cli.shape == py.shape == (101, len(h_cli))
    for name in ["t", "x_q", "z_q", "phi", "theta", "alpha", "beta", "xp_x", "f1", "f4"]:
        j = h_cli.index(name)
        # The last row's rotor thrusts are the ones applied from then on: the CLI's controller
        # ticks once more there, a stepped run's last command holds.
        rows = slice(None, -1) if name.startswith("f") else slice(None)
        d = np.max(np.abs(cli[rows, j] - py[rows, j]))
        assert d <= 1e-12, (name, d)
    assert json.loads((tmp_path / "py" / "metrics.json").read_text())["plant"] == "analytic"
    assert (tmp_path / "py" / "manifest.json").is_file()
    with pytest.raises(ValueError, match="ended"):
        sim.step(rotor_thrusts=[3.0] * 4)
    with pytest.raises(ValueError, match="record=True"):
        uosl.Simulator(sc).write(tmp_path / "none")
