"""The Python API against the CLI and the Rust library (run by scripts/python-tests.sh)."""

import csv
import json
import os
import pathlib
import subprocess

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
