"""``python -m uosl.bench``: steps per second of the Python API beside the Rust closed loop
measured in the same run (docs/learning.md 7).

Rows, on each plant, all on the bundled hover_swing scenario (1 kHz agent over 1 ms plant steps,
so one agent step is one plant step):

- ``Rust closed loop (1 thread)``: the scenario's whole loop in Rust (the proposed controller,
  sensors, motors, plant), the reference of the ratio column;
- ``Simulator.step``: one plant step from Python with rotor thrusts;
- ``SlungLoadEnv.step``: one agent step of one environment (default action, rotor thrusts at
  hover; an episode that ends is reset, as in training);
- ``SlungLoadVecEnv.step (N envs)``: environment steps per second, summed over the batch;
- ``Rust batch (N envs, no Python)``: the same batch stepped from Rust alone, so the vector
  environment's Python overhead is the ratio of the two;
- ``... attitude action``: the vector environment with the scenario's attitude loop under the
  agent (level, hover collective).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from . import Simulator, _uosl, bundled_scenario, load_scenario


def _rate(step, min_s: float, batch: int = 1) -> float:
    """Steps per second of ``step()`` (each worth ``batch`` steps): the median of 5 passes of at
    least ``min_s / 5`` seconds each."""
    step()  # warm up
    rates = []
    for _ in range(5):
        n, t0 = 0, time.perf_counter()
        while True:
            for _ in range(20):
                step()
            n += 20
            dt = time.perf_counter() - t0
            if dt >= min_s / 5:
                break
        rates.append(n * batch / dt)
    return float(np.median(rates))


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
        rust = _uosl.rust_closed_loop_rate(sc, plant, min_s)
        here = [("Rust closed loop (1 thread)", rust)]

        sim = Simulator(sc, plant=plant)

        def plant_step():
            # Open loop, the swinging load tips the vehicle over within seconds: start again.
            if sim.time >= 1.0:
                sim.reset()
            sim.step([hover_thrust] * 4)

        here.append(("Simulator.step", _rate(plant_step, min_s)))

        env = SlungLoadEnv(sc, plant=plant)
        env.reset(seed=0)
        a = np.full(4, hover_action)

        def one():
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

        here.append(("SlungLoadEnv.step", _rate(one, min_s)))
        for n in sizes:
            venv = SlungLoadVecEnv(n, sc, plant=plant)
            venv.reset(seed=0)
            batch = np.tile(a, (n, 1))
            here.append((f"SlungLoadVecEnv.step ({n} envs)", _rate(lambda: venv.step(batch), min_s, n)))
        n = max(sizes)
        here.append((f"Rust batch ({n} envs, no Python)",
                     _uosl.rust_batch_rate(sc, n, "rotor_thrusts", [hover_action] * 4, plant, min_s)))
        venv = SlungLoadVecEnv(n, sc, plant=plant, action="attitude")
        venv.reset(seed=0)
        batch = np.tile([0.0, 0.0, 0.0, hover_up], (n, 1))
        here.append((f"SlungLoadVecEnv.step ({n} envs), attitude action",
                     _rate(lambda: venv.step(batch), min_s, n)))
        rows += [dict(plant=plant, what=w, steps_per_s=r, vs_rust=r / rust) for w, r in here]
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uosl.bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--plants", default="analytic,rapier", help="comma-separated plants")
    ap.add_argument("--sizes", default="16,64,256", help="vector environment sizes")
    ap.add_argument("--seconds", type=float, default=1.0, help="timed wall per row [s]")
    ap.add_argument("--scenario", default=None, help="scenario file (default: bundled hover_swing)")
    ap.add_argument("--json", action="store_true", help="rows as JSON")
    a = ap.parse_args(argv)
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
