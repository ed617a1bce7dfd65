"""The gymnasium environments, the sweep executors and the benchmark (scripts/python-tests.sh)."""

import hashlib
import os
import pathlib
import subprocess
import sys
import threading
import time
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uosl
import uosl.envs
from uosl.envs import SlungLoadEnv, SlungLoadVecEnv

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "assets" / "scenarios"
UOSL_BIN = os.environ.get("UOSL_BIN", str(ROOT / "target" / "release" / "uosl"))
HOVER = (1.32 + 0.066) * 9.81


@pytest.mark.parametrize("plant", ["analytic", "rapier"])
@pytest.mark.parametrize("action", ["rotor_thrusts", "wrench", "attitude"])
def test_check_env_passes(plant, action):
    env = SlungLoadEnv(plant=plant, action=action, initial_spread={"swing_deg": 5.0})
    with warnings.catch_warnings():
        # gymnasium recommends [-1, 1] action spaces; wrench and attitude are physical units.
        warnings.filterwarnings("ignore", message=".*symmetric and normalized.*")
        check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=5)
    assert env.observation_space.contains(obs) and env.action_space.contains(env.action_space.sample())
    assert obs.dtype == np.float64 and obs.shape == (23,)
    assert uosl.envs.observation_names()[12] == "swing_alpha"


def test_registered_and_made():
    env = gym.make("uosl/SlungLoad-v0", plant="analytic", action="wrench")
    obs, _ = env.reset(seed=0)
    obs2, r, term, trunc, info = env.step(np.array([HOVER, 0, 0, 0]))
    assert not term and not trunc and np.isfinite(r)
    # The hover_swing scenario's 10°, -10° swing is in the observation (perfect sensors).
    assert abs(obs[12] - np.radians(10)) < 1e-12 and abs(obs[13] + np.radians(10)) < 1e-12


def test_bad_arguments_are_config_errors():
    with pytest.raises(uosl.ConfigError, match="action"):
        SlungLoadEnv(action="thrust")
    with pytest.raises(uosl.ConfigError, match="initial_spread"):
        SlungLoadEnv(initial_spread={"swing": 5})
    with pytest.raises(uosl.ConfigError, match="90"):
        SlungLoadEnv(initial_spread={"swing_deg": 85})
    with pytest.raises(uosl.ConfigError, match="closed-loop"):
        SlungLoadEnv(scenario=SCENARIOS / "hover_trim.toml")
    with pytest.raises(uosl.ConfigError, match="failure_tilt_deg"):
        SlungLoadEnv(set={"limits.failure_tilt_deg": 95})
    env = SlungLoadEnv(plant="analytic")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="component 2"):
        env.step([0.0, 0.0, float("nan"), 0.0])
    with pytest.raises(ValueError):
        env.step([0.0, 0.0])


def test_termination_and_truncation():
    # Full thrust on rotors 2 and 3, none on 1 and 4: rolls past the 45° bound.
    env = SlungLoadEnv(plant="analytic")
    env.reset(seed=0)
    for k in range(5000):
        obs, r, term, trunc, info = env.step([-1.0, 1.0, 1.0, -1.0])
        if term:
            break
    assert term and "tilt" in info["failure"] and abs(env.state["q"][3]) > np.radians(45)
    env = SlungLoadEnv(plant="analytic", action="attitude", set={"duration": 0.02})
    env.reset(seed=0)
    flags = [env.step([0, 0, 0, HOVER])[3] for _ in range(20)]
    assert flags == [False] * 19 + [True] and env.max_episode_steps == 20


def _roll(n, seed, steps, plant="analytic"):
    venv = SlungLoadVecEnv(
        n, scenario=SCENARIOS / "gust_step.toml", plant=plant, set={"duration": 0.05},
        initial_spread={"swing_deg": 5.0, "uav_velocity_m_s": 0.2},
    )
    obs, _ = venv.reset(seed=seed)
    rng = np.random.default_rng(7)
    out = [obs]
    rewards = []
    for _ in range(steps):
        a = rng.uniform(-0.2, 0.3, size=(n, 4))
        obs, r, term, trunc, infos = venv.step(a)
        out.append(obs)
        rewards.append(r)
    return np.array(out), np.array(rewards)


def test_vector_env_is_deterministic_and_matches_single_envs():
    a_obs, a_r = _roll(5, 11, 80)
    b_obs, b_r = _roll(5, 11, 80)
    assert np.array_equal(a_obs, b_obs) and np.array_equal(a_r, b_r)
    c_obs, _ = _roll(5, 12, 80)
    assert not np.array_equal(a_obs, c_obs)
    # Environment 2 of a batch seeded 11 is the single env seeded 13 with the same actions.
    env = SlungLoadEnv(
        scenario=SCENARIOS / "gust_step.toml", plant="analytic", set={"duration": 0.05},
        initial_spread={"swing_deg": 5.0, "uav_velocity_m_s": 0.2},
    )
    obs, _ = env.reset(seed=13)
    assert np.array_equal(obs, a_obs[0, 2])
    rng = np.random.default_rng(7)
    for k in range(40):
        a = rng.uniform(-0.2, 0.3, size=(5, 4))
        obs, *_ = env.step(a[2])
        assert np.array_equal(obs, a_obs[k + 1, 2]), k


def test_vector_env_next_step_autoreset():
    venv = SlungLoadVecEnv(3, plant="analytic", action="attitude", set={"duration": 0.01})
    first, _ = venv.reset(seed=0)
    a = np.tile([0.0, 0.0, 0.0, HOVER], (3, 1))
    for k in range(10):
        obs, r, term, trunc, info = venv.step(a)
    assert trunc.all() and not term.any()
    obs, r, term, trunc, info = venv.step(a)
    assert (r == 0).all() and not trunc.any() and not term.any()
    assert np.array_equal(obs, first)  # no spread, perfect sensors: the same start
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP


def test_vector_env_same_bits_on_one_or_two_threads(tmp_path):
    script = (
        "import sys, hashlib, numpy as np; sys.path.insert(0, %r);"
        "from test_envs import _roll; o, r = _roll(6, 3, 60, 'rapier');"
        "print(hashlib.sha256(o.tobytes() + r.tobytes()).hexdigest())"
    ) % str(pathlib.Path(__file__).parent)
    digests = set()
    for threads in ["1", "2"]:
        env = {**os.environ, "RAYON_NUM_THREADS": threads}
        out = subprocess.run([sys.executable, "-c", script], env=env, check=True,
                             capture_output=True, text=True)
        digests.add(out.stdout.strip())
    assert len(digests) == 1, digests


def test_the_gil_is_released_while_a_batch_steps():
    """While a second thread's batch step runs in Rust (tens of milliseconds), this thread keeps
    running Python: the longest gap between its clock readings stays far below the step. A step
    holding the GIL would stop this thread for the whole Rust call (Python switches threads only
    between bytecodes)."""
    # A 100 Hz agent over 10 µs plant steps: 1000 plant steps per agent step, 256 envs (about
    # 0.1 s a step here, 25 ms at 64 envs: too close to the 30 ms floor below).
    venv = SlungLoadVecEnv(256, plant="analytic", action="attitude",
                           set={"controller.rate_hz": 100.0, "plant.dt": 1e-5, "duration": 1.0})
    venv.reset(seed=0)
    a = np.tile([0.0, 0.0, 0.0, HOVER], (256, 1))
    started = threading.Event()
    done = threading.Event()
    intervals = []

    def worker():
        try:
            started.set()
            for _ in range(3):
                t0 = time.perf_counter()
                venv.step(a)
                intervals.append((t0, time.perf_counter()))
        finally:
            done.set()

    readings = []
    t = threading.Thread(target=worker)
    t.start()
    started.wait()
    while not done.is_set():
        readings.append(time.perf_counter())
    t.join()
    assert len(intervals) == 3, "the batch stepped from a second thread"
    readings = np.array(readings)
    for t0, t1 in intervals:
        assert t1 - t0 > 0.03, "a step long enough to see"
        inside = readings[(readings > t0) & (readings < t1)]
        gap = np.max(np.diff(np.concatenate([[t0], inside, [t1]])))
        # Released: gaps of a switch interval (5 ms) at most, while the step's thread takes the
        # GIL back for its Python parts; held: one gap of the whole Rust call.
        assert gap < 0.5 * (t1 - t0), (t1 - t0, gap)


def test_episodes_record_to_rrd(tmp_path):
    env = SlungLoadEnv(plant="analytic", render_mode="rrd", rrd_dir=tmp_path, set={"duration": 0.2})
    for seed in [0, 1]:
        env.reset(seed=seed)
        for _ in range(200):
            _, _, term, trunc, _ = env.step([0.05] * 4)
            if term or trunc:
                break
    env.close()
    files = sorted(tmp_path.glob("episode_*.rrd"))
    assert [f.name for f in files] == ["episode_0000.rrd", "episode_0001.rrd"]
    assert all(f.stat().st_size > 1000 for f in files) and env.recordings == files


def test_custom_reward_and_weights():
    env = SlungLoadEnv(plant="analytic", reward=lambda e, obs, a: -float(np.abs(e.state["q"][6])))
    env.reset(seed=0)
    _, r, *_ = env.step([0.0] * 4)
    assert abs(r + abs(env.state["q"][6])) < 1e-15
    a = SlungLoadEnv(plant="analytic", reward_weights={"alive": 0.0, "swing": 0.0, "effort": 0.0})
    a.reset(seed=0)
    _, r, *_ = a.step([0.0] * 4)
    v = a.state["load_velocity"]
    assert abs(r + float(v @ v)) < 1e-12  # only the tracking term: -|v_p - 0|²


def test_simulator_estimate_is_the_sensors():
    sc = uosl.load_scenario(SCENARIOS / "gust_step.toml")
    sim = uosl.Simulator(sc, plant="analytic")
    for _ in range(20):
        sim.step([3.4] * 4)
    e, s = sim.estimate, sim.state
    assert not np.array_equal(e["attitude"], s["q"][3:6])  # noise and delay
    assert np.allclose(e["attitude"], s["q"][3:6], atol=0.02)
    assert sim.reference["load_velocity"].shape == (3,)
    perfect = uosl.Simulator(uosl.load_scenario(SCENARIOS / "hover_swing.toml"), plant="analytic")
    perfect.step([3.4] * 4)
    assert np.array_equal(perfect.estimate["swing_angles"], perfect.state["q"][6:8])


def test_builtin_controllers_with_gains():
    sc = uosl.load_scenario(SCENARIOS / "hover_swing.toml", set={"plant.kind": "analytic", "duration": 2.0})
    base = uosl.simulate(sc, controller=uosl.controllers.Proposed(sc))
    tuned_c = uosl.controllers.Proposed(sc, gains={"k_eta": [20.0, 20.0, 10.0]})
    tuned = uosl.simulate(sc, controller=tuned_c)
    via_set = uosl.simulate(uosl.load_scenario(
        SCENARIOS / "hover_swing.toml",
        set={"plant.kind": "analytic", "duration": 2.0, "controller.gains.proposed.k_eta": [20.0, 20.0, 10.0]}))
    assert np.max(np.abs(tuned.trajectory["phi"] - via_set.trajectory["phi"])) <= 1e-12
    assert np.max(np.abs(tuned.trajectory["phi"] - base.trajectory["phi"])) > 1e-6
    with pytest.raises(uosl.ConfigError, match="k_nope"):
        uosl.controllers.Pid(sc, gains={"k_nope": [1.0]})
    with pytest.raises(uosl.ConfigError, match="k_eta.*expected 3 component"):
        uosl.controllers.Proposed(sc, gains={"k_eta": 20.0})
    # From a vehicle file: its default [controller] options are hover_swing's, so the flight is
    # the one from the scenario, bit for bit.
    vehicle = ROOT / "assets" / "vehicles" / "paper_quad.toml"
    from_vehicle = uosl.controllers.Proposed(vehicle, gains={"k_eta": [20.0, 20.0, 10.0]})
    assert from_vehicle.scenario.name == "paper_quad" and from_vehicle.scenario.rate_hz == 1000.0
    flown = uosl.simulate(sc, controller=from_vehicle)
    for name in ["phi", "beta", "f1"]:
        assert np.array_equal(flown.trajectory[name], tuned.trajectory[name]), name
    with pytest.raises(uosl.ConfigError, match=r"paper_quad\.toml.*k_nope"):
        uosl.controllers.Pid(vehicle, gains={"k_nope": [1.0]})
    with pytest.raises(TypeError, match="scenario or vehicle file"):
        uosl.controllers.Pid(sc.vehicle)


def test_bundled_assets():
    p = uosl.bundled_scenario("flight_L012")
    assert p.read_text() == (SCENARIOS / "flight_L012.toml").read_text()
    assert uosl.load_scenario(p).name == "flight_L012"
    with pytest.raises(uosl.ConfigError, match="hover_swing"):
        uosl.bundled_scenario("nope")


SWEEP = """
name = "py_exec"
scenario = "{scenario}"
mode = "random"
runs = 3
seed = 9
controllers = ["proposed", "pid"]
set = {{ duration = 1.0 }}

[[vary]]
field = "wind.turbulence_w20"
uniform = [0.0, 10.0]
"""


def _sweep_file(tmp_path):
    f = tmp_path / "sweep.toml"
    f.write_text(SWEEP.format(scenario=(SCENARIOS / "gust_step.toml").as_posix()))
    return f


def _cli_sweep(tmp_path, f):
    out = tmp_path / "cli"
    subprocess.run([UOSL_BIN, "-q", "sweep", str(f), "--out", str(out)], check=True)
    return out


def test_sweep_on_a_process_pool_is_the_cli_s(tmp_path):
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing

    f = _sweep_file(tmp_path)
    cli = _cli_sweep(tmp_path, f)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as ex:
        out = uosl.sweep(f, executor=ex, out=tmp_path / "py", progress=False)
    for name in ["results.csv", "summary.md"]:
        assert (out / name).read_bytes() == (cli / name).read_bytes(), name
    default = uosl.sweep(f, out=tmp_path / "py_default", progress=False)
    assert (default / "results.csv").read_bytes() == (cli / "results.csv").read_bytes()


def test_a_script_s_sweep_on_the_default_pool(tmp_path):
    # The default pool's spawned workers import the calling script: under the __main__ guard
    # the sweep is the CLI's; at the top level the script fails, saying to add the guard,
    # instead of multiprocessing's bootstrap error and a broken pool.
    f = _sweep_file(tmp_path)
    cli = _cli_sweep(tmp_path, f)
    out = tmp_path / "script"
    call = f"import uosl\n{{}}uosl.sweep({str(f)!r}, out={str(out)!r}, progress=False)\n"
    guarded = tmp_path / "guarded.py"
    guarded.write_text(call.format('if __name__ == "__main__":\n    '))
    subprocess.run([sys.executable, str(guarded)], check=True, cwd=tmp_path, timeout=300)
    assert (out / "results.csv").read_bytes() == (cli / "results.csv").read_bytes()
    unguarded = tmp_path / "unguarded.py"
    unguarded.write_text(call.format(""))
    run = subprocess.run([sys.executable, str(unguarded)], cwd=tmp_path, timeout=300,
                         capture_output=True, text=True)
    assert run.returncode != 0
    assert "uosl.sweep called while a worker process imports its script" in run.stderr
    assert "RuntimeError: uosl.sweep: a worker process of the default pool stopped" in run.stderr
    assert 'if __name__ == "__main__":' in run.stderr.splitlines()[-1], run.stderr


def test_sweep_on_a_local_dask_cluster_is_the_cli_s(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    f = _sweep_file(tmp_path)
    cli = _cli_sweep(tmp_path, f)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            out = uosl.sweep(f, executor=client, out=tmp_path / "dask", progress=False)
    for name in ["results.csv", "summary.md"]:
        assert (out / name).read_bytes() == (cli / name).read_bytes(), name


def test_sweep_rows_are_checked_job_by_job(tmp_path):
    """An executor's rows must be this sweep's jobs, each once: a made-up or repeated row is a
    ValueError, not a results.csv; an index the sweep does not have is refused."""
    import json as _json
    from uosl import _uosl

    f = _sweep_file(tmp_path)
    jobs = _uosl.sweep_jobs(str(f))
    assert jobs == 6
    with pytest.raises(ValueError, match="not a job"):
        _uosl.sweep_run_job(str(f), 10**12)
    with pytest.raises(ValueError, match="not a job"):
        _uosl.sweep_run_job(str(f), jobs)
    row = _json.loads(_uosl.sweep_run_job(str(f), 0))
    alien = dict(row, run=999999)
    with pytest.raises(ValueError, match="run 999999"):
        _uosl.sweep_write(str(f), [_json.dumps(alien)] * jobs, str(tmp_path / "a"))
    rows = [_uosl.sweep_run_job(str(f), i) for i in range(jobs)]
    with pytest.raises(ValueError, match="given twice"):
        _uosl.sweep_write(str(f), [rows[0]] * jobs, str(tmp_path / "b"))
    reseeded = dict(_json.loads(rows[1]), seed=1)
    with pytest.raises(ValueError, match="not a job"):
        _uosl.sweep_write(str(f), [rows[0], _json.dumps(reseeded)] + rows[2:], str(tmp_path / "c"))
    out = _uosl.sweep_write(str(f), rows, str(tmp_path / "d"))
    assert (pathlib.Path(out) / "sweep.json").is_file()


def test_bench_runs():
    out = subprocess.run(
        [sys.executable, "-m", "uosl.bench", "--plants", "analytic", "--sizes", "4",
         "--seconds", "0.05", "--json"], check=True, capture_output=True, text=True)
    import json
    rows = json.loads(out.stdout)
    assert {r["what"] for r in rows} >= {"Rust closed loop (1 thread)", "SlungLoadEnv.step"}
    assert any(r["what"].startswith("Rust closed loop x") for r in rows)
    assert all(r["steps_per_s"] > 0 for r in rows)


def test_the_cores_ceiling_checks_its_thread_count():
    sc = uosl.load_scenario(uosl.bundled_scenario("hover_swing"), set={"plant.kind": "analytic"})
    assert uosl._uosl.rust_closed_loop_threads_rate(sc, 2, "analytic", 0.02) > 0
    with pytest.raises(ValueError, match="threads"):
        uosl._uosl.rust_closed_loop_threads_rate(sc, 0, "analytic", 0.02)


def test_examples_run():
    """The README's examples: a Python PD controller against the proposed one, and a random
    rollout of the vector environment (shortened)."""
    ex = ROOT / "python" / "examples"
    out = subprocess.run([sys.executable, str(ex / "pd_controller.py"), "--duration", "5"],
                         check=True, capture_output=True, text=True).stdout
    assert "Python PD" in out and "proposed" in out
    out = subprocess.run([sys.executable, str(ex / "random_rollout.py"), "--envs", "8", "--steps", "200"],
                         check=True, capture_output=True, text=True).stdout
    assert "env-steps/s" in out
