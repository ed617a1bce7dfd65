"""A short PPO training run with Stable-Baselines3 on the slung-load environment (documented, not
run in CI: it needs `pip install stable-baselines3 torch` and minutes of CPU).

The task is the bundled hover_swing scenario: hold the load still (zero load velocity) from a
10° initial swing, with the agent commanding attitude and collective (the scenario's attitude
loop flies them), at 100 Hz. Actions are rescaled to [-1, 1] for PPO.

    pip install stable-baselines3 torch
    python python/examples/train_ppo.py --timesteps 200000
"""

import argparse

import gymnasium as gym
import numpy as np

import uosl.envs  # noqa: F401  (registers uosl/SlungLoad-v0)


def make_env():
    env = gym.make(
        "uosl/SlungLoad-v0",
        plant="analytic",
        action="attitude",
        set={"controller.rate_hz": 100.0, "duration": 10.0},
        initial_spread={"swing_deg": 10.0, "uav_velocity_m_s": 0.5},
    )
    env = gym.wrappers.RescaleAction(env, min_action=-1.0, max_action=1.0)
    # Positions and rates have wide bounds; PPO learns better on normalised observations.
    return gym.wrappers.NormalizeObservation(env)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--timesteps", type=int, default=200_000)
    a = ap.parse_args()
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(make_env, n_envs=8)
    model = PPO("MlpPolicy", venv, verbose=1, n_steps=1024, batch_size=256)
    model.learn(total_timesteps=a.timesteps)
    model.save("ppo_slung_load")
    env = make_env()
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, r, term, trunc, _ = env.step(action)
        total += r
        done = term or trunc
    print(f"evaluation return {total:.1f} (alive 1 per step: at most {int(10.0 * 100)})")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
