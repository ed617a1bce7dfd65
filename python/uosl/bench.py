"""``python -m uosl.bench``: steps per second of the Python API beside the Rust closed loop
measured in the same run (docs/learning.md 7).

Rows, on each plant, all on the bundled hover_swing scenario (1 kHz agent over 1 ms plant steps,
so one agent step is one plant step):

- ``Rust closed loop (1 thread)``: the scenario's whole loop in Rust (the proposed controller,
  sensors, motors, plant), the reference of the ratio column;
- ``Rust closed loop xN (N threads, nothing shared)``: N independent copies of that loop, one per
  core (N = the machine's CPU count), summed: what the cores give for work that shares nothing,
  the ceiling of any batch on this machine at the time of the run;
- ``Simulator.step``: one plant step from Python with rotor thrusts;
- ``SlungLoadEnv.step``: one agent step of one environment (default action, rotor thrusts at
  hover; an episode that ends is reset, as in training);
- ``SlungLoadVecEnv.step (N envs)``: environment steps per second, summed over the batch;
- ``Rust batch (N envs, no Python)``: the same batch stepped from Rust alone, so the vector
  environment's Python overhead is the ratio of the two;
- ``... attitude action``: the vector environment with the scenario's attitude loop under the
  agent (level, hover collective).

Every row is timed in passes that alternate with passes of the Rust closed loop, and its ratio
is the median of the per-pair ratios (see ``_paired``); the closed loop's figure is the median
of all its passes.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

import numpy as np

from . import Simulator, _uosl, bundled_scenario, load_scenario


def _passes(step, seconds: float, passes: int, batch: int = 1) -> list[float]:
    """Steps per second of ``step()`` (each worth ``batch`` steps) in ``passes`` passes of at
    least ``seconds`` each."""
    rates = []
    for _ in range(passes):
        n, t0 = 0, time.perf_counter()
        while True:
            for _ in range(20):
                step()
            n += 20
            dt = time.perf_counter() - t0
            if dt >= seconds:
                break
        rates.append(n * batch / dt)
    return rates


PASSES = 7


def _paired(step, reference, min_s: float, batch: int = 1) -> tuple[float, float, list[float]]:
    """``step``'s steps per second and its ratio to ``reference`` (a callable giving the Rust
    closed loop's steps per second over a pass), timed in alternating passes: reference, row,
    reference, row, ... The ratio is the median of the per-pair ratios, so a drift in the
    machine's speed over the benchmark (seen here: 370 000 to 570 000 closed-loop steps/s in
    one day) moves both sides of a pair alike. Also returns the reference's passes."""
    step()  # warm up
    pass_s = min_s / PASSES
    refs, rates = [], []
    for _ in range(PASSES):
        refs.append(reference(pass_s))
        rates += _passes(step, pass_s, 1, batch)
    ratios = [r / f for r, f in zip(rates, refs)]
    return float(np.median(rates)), float(np.median(ratios)), refs


def run(plants=("analytic", "rapier"), sizes=(16, 64, 256), min_s: float = 1.0, scenario=None):
    """The benchmark's rows: dicts of ``plant``, ``what``, ``steps_per_s``, ``vs_rust``."""
    from .envs import SlungLoadEnv, SlungLoadVecEnv

    path = scenario or bundled_scenario("hover_swing")
    rows = []
    for plant in plants:
        # Episodes long enough that few timed passes cross an episode's end.
        sc = load_scenario(path, set={"duration": 600.0, "plant.kind": plant})
        v = sc.vehicle
        hover_thrust = v["hover_rotor_thrust"]
        hover_up = 4 * hover_thrust
        hover_action = 2.0 * hover_thrust / v["max_rotor_thrust"] - 1.0

        def reference(seconds, sc=sc, plant=plant):
            return _uosl.rust_closed_loop_rate(sc, plant, seconds)

        here = []  # (what, steps/s, ratio)
        all_refs: list[float] = []

        def timed(what, step, batch=1):
            rate, ratio, refs = _paired(step, reference, min_s, batch)
            all_refs.extend(refs)
            here.append((what, rate, ratio))

        # The machine's ceiling for the batches: independent closed loops, one per core.
        threads = os.cpu_count() or 1
        refs, rates = [], []
        for _ in range(PASSES):
            refs.append(reference(min_s / PASSES))
            rates.append(_uosl.rust_closed_loop_threads_rate(sc, threads, plant, min_s / PASSES))
        all_refs.extend(refs)
        here.append((f"Rust closed loop x{threads} ({threads} threads, nothing shared)",
                     float(np.median(rates)),
                     float(np.median([r / f for r, f in zip(rates, refs)]))))

        sim = Simulator(sc, plant=plant)

        def plant_step():
            # Open loop, the swinging load tips the vehicle over within seconds: start again.
            if sim.time >= 1.0:
                sim.reset()
            sim.step([hover_thrust] * 4)

        timed("Simulator.step", plant_step)

        env = SlungLoadEnv(sc, plant=plant)
        env.reset(seed=0)
        a = np.full(4, hover_action)

        def one():
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

        timed("SlungLoadEnv.step", one)
        for n in sizes:
            venv = SlungLoadVecEnv(n, sc, plant=plant)
            venv.reset(seed=0)
            batch = np.tile(a, (n, 1))
            timed(f"SlungLoadVecEnv.step ({n} envs)", lambda: venv.step(batch), n)
            del venv
        n = max(sizes)
        # The Rust-only batch times itself: one pass per call, paired like the rest.
        rust_batch = [0.0]

        def batch_pass(seconds, n=n):
            rust_batch[0] = _uosl.rust_batch_rate(
                sc, n, "rotor_thrusts", [hover_action] * 4, plant, seconds)

        refs, rates = [], []
        for _ in range(PASSES):
            refs.append(reference(min_s / PASSES))
            batch_pass(min_s / PASSES)
            rates.append(rust_batch[0])
        all_refs.extend(refs)
        here.append((f"Rust batch ({n} envs, no Python)", float(np.median(rates)),
                     float(np.median([r / f for r, f in zip(rates, refs)]))))
        venv = SlungLoadVecEnv(n, sc, plant=plant, action="attitude")
        venv.reset(seed=0)
        batch = np.tile([0.0, 0.0, 0.0, hover_up], (n, 1))
        timed(f"SlungLoadVecEnv.step ({n} envs), attitude action", lambda: venv.step(batch), n)
        del venv
        here.insert(0, ("Rust closed loop (1 thread)", float(np.median(all_refs)), 1.0))
        rows += [dict(plant=plant, what=w, steps_per_s=r, vs_rust=q) for w, r, q in here]
    return rows


def ros_rows(domain: int = 91) -> list[dict]:
    """The ROS 2 node's cost (needs rclpy, ``pip install "./python[ros]"``): its free-running
    real-time factor on E3 (flight_L012, analytic, the scenario's own controllers flown in Rust
    by ``--command load_position`` with no command sent, as fast as it goes)
    and the lockstep round trip per control period with the example PD controller in another
    process (hover_swing, analytic), each less the processes' start (a run of one period)."""
    import subprocess

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain),
               RMW_IMPLEMENTATION="rmw_fastrtps_cpp")
    e3 = str(bundled_scenario("flight_L012"))
    hover = str(bundled_scenario("hover_swing"))
    # The example is not installed with the package: run from a checkout's root.
    example = pathlib.Path("python") / "examples" / "ros_pd_controller.py"

    def report(out: str) -> tuple[float, float]:
        # The node's own last line: its real-time factor and wall per control period, from
        # after discovery to the end (process start and discovery left out).
        line = next(x for x in reversed(out.splitlines()) if "x real time" in x)
        factor = float(line.split("x real time")[0].split()[-1])
        per = float(line.split(" us a period")[0].split()[-1])
        return factor, per

    free = subprocess.run([sys.executable, "-m", "uosl.ros", e3, "--plant", "analytic", "--rate",
                           "1e9", "--command", "load_position"],
                          env=env, check=True, capture_output=True, text=True)
    factor, _ = report(free.stdout + free.stderr)
    node = subprocess.Popen([sys.executable, "-m", "uosl.ros", hover, "--plant", "analytic",
                             "--lockstep", "--set", "duration=5.0"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ctrl = subprocess.Popen([sys.executable, str(example), hover, "--timeout", "5"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out, _ = node.communicate()
    ctrl.wait()
    _, round_trip_us = report(out)
    return [
        {"what": "ROS node, free-running on E3 (real-time factor)", "value": factor},
        {"what": "ROS node, lockstep round trip per control period [µs]", "value": round_trip_us},
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uosl.bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--plants", default="analytic,rapier", help="comma-separated plants")
    ap.add_argument("--sizes", default="16,64,256", help="vector environment sizes")
    ap.add_argument("--seconds", type=float, default=1.0, help="timed wall per row [s]")
    ap.add_argument("--scenario", default=None, help="scenario file (default: bundled hover_swing)")
    ap.add_argument("--json", action="store_true", help="rows as JSON")
    ap.add_argument("--ros", action="store_true", help="the ROS 2 node's rows only (needs rclpy)")
    a = ap.parse_args(argv)
    if a.ros:
        for r in ros_rows():
            print(f"{r['what']:60} {r['value']:12,.1f}")
        return 0
    rows = run(
        plants=tuple(a.plants.split(",")),
        sizes=tuple(int(s) for s in a.sizes.split(",")),
        min_s=a.seconds,
        scenario=a.scenario,
    )
    if a.json:
        print(json.dumps(rows))
        return 0
    print(f"{'plant':9} {'what':50} {'steps/s':>12} {'vs Rust':>8}")
    for r in rows:
        print(f"{r['plant']:9} {r['what']:50} {r['steps_per_s']:12,.0f} {r['vs_rust']:8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
