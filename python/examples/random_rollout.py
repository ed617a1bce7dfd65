"""A random-policy rollout of the vector environment: 64 slung-load quadrotors on the analytic
plant stepped together in Rust, with actions around hover, next-step autoreset, and the episode
returns and lengths collected in numpy.

    python python/examples/random_rollout.py [--envs 64] [--steps 2000] [--plant analytic]
"""

import argparse
import time

import numpy as np

from uosl.envs import SlungLoadVecEnv


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--plant", default="analytic", choices=["analytic", "rapier"])
    a = ap.parse_args()
    env = SlungLoadVecEnv(a.envs, plant=a.plant, initial_spread={"swing_deg": 10.0})
    v = env.scenario.vehicle
    hover = 2 * v["hover_rotor_thrust"] / v["max_rotor_thrust"] - 1  # normalised hover thrust
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    ret = np.zeros(a.envs)
    length = np.zeros(a.envs, dtype=int)
    returns, lengths, failures = [], [], 0
    t0 = time.perf_counter()
    for _ in range(a.steps):
        actions = np.clip(hover + 0.05 * rng.standard_normal((a.envs, 4)), -1, 1)
        obs, r, term, trunc, info = env.step(actions)
        ret += r
        length += 1
        done = term | trunc
        failures += int(term.sum())
        returns += ret[done].tolist()
        lengths += length[done].tolist()
        ret[done] = 0.0
        length[done] = 0
    wall = time.perf_counter() - t0
    print(f"{a.envs} envs x {a.steps} steps on {a.plant}: {a.envs * a.steps / wall:,.0f} env-steps/s")
    if returns:
        print(f"{len(returns)} episodes ended ({failures} failed): mean return {np.mean(returns):.1f},"
              f" mean length {np.mean(lengths):.0f} steps")


if __name__ == "__main__":
    main()
