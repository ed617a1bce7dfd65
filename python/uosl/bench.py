"""``python -m uosl.bench``: steps per second of the Python API beside the Rust closed loop
measured in the same run (docs/learning.md 7).

Rows, on each plant: ``Simulator.step`` (one plant step with rotor thrusts), ``SlungLoadEnv.step``
(one agent step, attitude action), the vector environment at 16/64/256 environments (environment steps per
second, summed over the batch), and the Rust closed loop of the same scenario on one thread
(controller, sensors, motors, disturbances, plant). The ratio column is each row over the Rust
closed loop.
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
            for _ in range(50):
                step()
            n += 50
            dt = time.perf_counter() - t0
            if dt >= min_s / 5:
                break
        rates.append(n * batch / dt)
    return float(np.median(rates))


def run(plants=("analytic", "rapier"), sizes=(16, 64, 256), min_s: float = 1.0, scenario=None):
    """The benchmark's rows: ``(plant, what, steps_per_s, ratio_to_rust)``."""
    from .envs import SlungLoadEnv, SlungLoadVecEnv

    path = scenario or bundled_scenario("hover_swing")
    rows = []
    for plant in plants:
        # Episodes long enough that no timed pass crosses an episode end.
        sc = load_scenario(path, set={"duration": 600.0, "plant.kind": plant})
        rust = _uosl.rust_closed_loop_rate(sc, plant, min_s)
        rows.append((plant, "Rust closed loop (1 thread)", rust, 1.0))

        sim = Simulator(sc, plant=plant)
        hover = [(1.32 + 0.066) * 9.81 / 4] * 4

        def plant_step():
            # Open loop, the swinging load tips the vehicle over within seconds: start again.
            if sim.time >= 1.0:
                sim.reset()
            sim.step(hover)

        rows.append((plant, "Simulator.step", _rate(plant_step, min_s), None))

        # The attitude action (level, hover collective): the attitude loop runs under the
        # agent, and the vehicle stays up for the whole timed pass.
        env = SlungLoadEnv(sc, plant=plant, action="attitude")
        env.reset(seed=0)
        a = np.array([0.0, 0.0, 0.0, (1.32 + 0.066) * 9.81])

        def one():
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

        rows.append((plant, "SlungLoadEnv.step", _rate(one, min_s), None))
        for n in sizes:
            venv = SlungLoadVecEnv(n, sc, plant=plant, action="attitude")
            venv.reset(seed=0)
            batch = np.tile(a, (n, 1))
            rows.append(
                (plant, f"SlungLoadVecEnv.step ({n} envs)",
                 _rate(lambda: venv.step(batch), min_s, batch=n), None)
            )
        rows = [(p, w, r, r / rust if p == plant else x) for p, w, r, x in rows]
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
        print(json.dumps([dict(plant=p, what=w, steps_per_s=r, vs_rust=x) for p, w, r, x in rows]))
        return 0
    print(f"{'plant':9} {'what':34} {'steps/s':>12} {'vs Rust':>8}")
    for p, w, r, x in rows:
        print(f"{p:9} {w:34} {r:12,.0f} {x:8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
