"""gymnasium environments: the slung-load quadrotor for learning agents (docs/learning.md).

``SlungLoadEnv`` is one episode of a scenario, stepped one controller period at a time;
``SlungLoadVecEnv`` steps many of them inside Rust in parallel (rayon, the GIL released),
with gymnasium's next-step autoreset. Both run the scenario's plant (rapier or analytic),
sensors, disturbances and motors, exactly as the CLI's runs do.

    import gymnasium as gym
    import uosl.envs  # registers uosl/SlungLoad-v0
    env = gym.make("uosl/SlungLoad-v0", plant="analytic", action="wrench")

Observation (23 float64, SI units and radians): the sensors' estimate (UAV velocity and
position NED, roll, pitch, yaw wrapped to ±π, Euler rates, swing angles and rates), the desired
load velocity, the load position error (zero for a velocity reference) and the desired yaw;
``observation_names()`` lists them. Actions: ``"rotor_thrusts"`` (4 in [-1, 1] over
[0, F_max]), ``"wrench"`` (collective thrust [N, up] and body torque [N·m, FRD]) or
``"attitude"`` (roll, pitch, yaw [rad] and collective [N], flown by the scenario's attitude
loop). Reward: ``alive − tracking e² − swing |σ|² − effort ¼Σ((F_i − F_hover)/F_max)²``
(weights 1, 1, 1, 0.1), or your callable. Termination: the scenario's ``[limits]
failure_swing_deg`` / ``failure_tilt_deg`` (45° unless set) or the plant leaving its domain;
truncation at the scenario's duration.
"""

from __future__ import annotations

import os
import pathlib
from typing import Any, Callable, Mapping, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from . import _register_envs, _uosl, load_scenario
from ._assets import bundled_scenario

__all__ = ["SlungLoadEnv", "SlungLoadVecEnv", "observation_names", "DEFAULT_SCENARIO"]

#: The scenario an environment flies unless told otherwise: hover with a 10° initial swing.
DEFAULT_SCENARIO = "hover_swing"

_SPREAD_KEYS = {
    # key: (first index in [q, qdot], length, scale to SI/radians)
    "uav_position_m": (0, 3, 1.0),
    "attitude_deg": (3, 3, np.pi / 180),
    "swing_deg": (6, 2, np.pi / 180),
    "uav_velocity_m_s": (8, 3, 1.0),
    "attitude_rates_deg_s": (11, 3, np.pi / 180),
    "swing_rates_deg_s": (14, 2, np.pi / 180),
}


def observation_names() -> list[str]:
    """The observation's components, in order."""
    return list(_uosl.observation_layout()[0])


def _observation_space() -> spaces.Box:
    _, lo, hi = _uosl.observation_layout()
    return spaces.Box(np.array(lo), np.array(hi), dtype=np.float64)


def _scenario(scenario: Any, set: Mapping[str, Any] | None) -> _uosl.Scenario:
    if scenario is None:
        scenario = bundled_scenario(DEFAULT_SCENARIO)
    if isinstance(scenario, _uosl.Scenario):
        if set:
            sets = dict(scenario.sets)
            return load_scenario(scenario.file, set={**sets, **set})
        return scenario
    p = pathlib.Path(os.fspath(scenario))
    if not p.suffix and not p.exists():
        p = bundled_scenario(str(scenario))
    return load_scenario(p, set=set)


def _spread(initial_spread: Mapping[str, Any] | None) -> list[float] | None:
    """Half-widths by key (scenario units: metres, degrees) as the 16 numbers of q and q̇."""
    if not initial_spread:
        return None
    v = [0.0] * 16
    for key, value in initial_spread.items():
        if key not in _SPREAD_KEYS:
            raise _uosl.ConfigError(
                f"initial_spread: unknown key {key!r} (one of {', '.join(_SPREAD_KEYS)})"
            )
        i, n, scale = _SPREAD_KEYS[key]
        w = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,))
        if not np.all(np.isfinite(w)) or np.any(w < 0):
            raise _uosl.ConfigError(f"initial_spread.{key}: {value!r} is not a half-width >= 0")
        v[i : i + n] = (w * scale).tolist()
    return v


def _weights(reward_weights: Mapping[str, float] | None) -> list[float] | None:
    if reward_weights is None:
        return None
    w = {"alive": 1.0, "tracking": 1.0, "swing": 1.0, "effort": 0.1}
    for k, x in reward_weights.items():
        if k not in w:
            raise _uosl.ConfigError(f"reward_weights: unknown weight {k!r} (one of {', '.join(w)})")
        w[k] = float(x)
    return [w["alive"], w["tracking"], w["swing"], w["effort"]]


class SlungLoadEnv(gym.Env):
    """One slung-load quadrotor episode (registered as ``uosl/SlungLoad-v0``).

    Parameters
    ----------
    scenario:
        A scenario file, a bundled scenario's name, or a :class:`uosl.Scenario`
        (default ``"hover_swing"``). It must be closed loop: its controller rate is the agent's
        step, its reference the task, its duration the episode length.
    plant:
        ``"analytic"`` or ``"rapier"`` (default: the scenario's).
    action:
        ``"rotor_thrusts"``, ``"wrench"`` or ``"attitude"``.
    set:
        Scenario edits as for :func:`uosl.load_scenario` (e.g. ``{"duration": 10}``).
    initial_spread:
        Half-widths of the uniform initial-state randomisation, by key: ``uav_position_m``,
        ``attitude_deg``, ``swing_deg``, ``uav_velocity_m_s``, ``attitude_rates_deg_s``,
        ``swing_rates_deg_s`` (a number or one per component).
    reward:
        ``reward(env, observation, action) -> float`` replacing the default reward (the env
        gives ``env.state``, ``env.reference``, ``env.time``).
    reward_weights:
        Weights of the default reward: ``alive``, ``tracking``, ``swing``, ``effort``.
    render_mode:
        ``"rrd"`` records every episode into ``rrd_dir/episode_NNNN.rrd`` for the rerun viewer.
    """

    metadata = {"render_modes": ["rrd"], "render_fps": 60}

    def __init__(
        self,
        scenario: Any = None,
        plant: str | None = None,
        action: str = "rotor_thrusts",
        set: Mapping[str, Any] | None = None,
        initial_spread: Mapping[str, Any] | None = None,
        reward: Callable[["SlungLoadEnv", np.ndarray, np.ndarray], float] | None = None,
        reward_weights: Mapping[str, float] | None = None,
        render_mode: str | None = None,
        rrd_dir: str | os.PathLike = "out/episodes",
    ):
        if render_mode not in (None, "rrd"):
            raise ValueError(f"render_mode: {render_mode!r} (None or 'rrd')")
        self.scenario = _scenario(scenario, set)
        self._core = _uosl.EpisodeCore(
            self.scenario, plant, action, _spread(initial_spread), _weights(reward_weights)
        )
        lo, hi = self._core.action_bounds()
        self.action_space = spaces.Box(np.array(lo), np.array(hi), dtype=np.float64)
        self.observation_space = _observation_space()
        self.action_kind = action
        self.render_mode = render_mode
        self._reward = reward
        self._rrd_dir = pathlib.Path(rrd_dir)
        self._episodes = 0
        self.recordings: list[pathlib.Path] = []

    @property
    def max_episode_steps(self) -> int:
        """Agent steps before truncation (the scenario's duration × its controller rate)."""
        return self._core.max_steps

    @property
    def step_s(self) -> float:
        """One agent step [s]."""
        return self._core.step_s

    @property
    def state(self) -> dict[str, np.ndarray]:
        """The true state (``q``, ``qdot``, ``load_position``, ``load_velocity``,
        ``cable_force``)."""
        return self._core.state

    @property
    def estimate(self) -> dict[str, Any]:
        """What the sensors give now."""
        return self._core.estimate

    @property
    def reference(self) -> dict[str, Any]:
        """The reference now."""
        return self._core.reference

    @property
    def time(self) -> float:
        """Simulated time of the episode [s]."""
        return self._core.time

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None and not (0 <= seed < 2**64):
            raise ValueError(f"seed: {seed} is not a 64-bit unsigned integer")
        self._finish_recording()
        obs = self._core.reset(seed)
        if self.render_mode == "rrd":
            self._rrd_dir.mkdir(parents=True, exist_ok=True)
            self._core.record_to(str(self._rrd_dir / f"episode_{self._episodes:04d}.rrd"))
        self._episodes += 1
        return obs, {"run_seed": self._core.run_seed}

    def step(self, action):
        obs, reward, terminated, truncated, failure = self._core.step(action)
        if self._reward is not None:
            reward = float(self._reward(self, obs, np.asarray(action, dtype=np.float64)))
        info = {} if failure is None else {"failure": failure}
        return obs, reward, terminated, truncated, info

    def render(self):
        """Nothing to return: with ``render_mode="rrd"`` the episode is recorded as it runs."""
        return None

    def _finish_recording(self):
        path = self._core.finish_recording()
        if path is not None:
            self.recordings.append(pathlib.Path(path))

    def close(self):
        self._finish_recording()
        super().close()


class SlungLoadVecEnv(gym.vector.VectorEnv):
    """``num_envs`` slung-load episodes stepped together inside Rust (rayon threads, the GIL
    released), batched numpy in and out, with next-step autoreset: the step after an episode
    ends resets it (reward 0, not terminated, not truncated). ``reset(seed=s)`` seeds
    environment ``i`` with ``s + i``, so a batch is bit-identical for the same seed whatever the
    thread count (``RAYON_NUM_THREADS``), and environment ``i`` is ``SlungLoadEnv`` reset with
    seed ``s + i``. Takes the arguments of :class:`SlungLoadEnv` except ``reward`` (a batched
    ``reward(env, observations, actions, rewards) -> rewards`` instead) and ``render_mode``.
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        scenario: Any = None,
        plant: str | None = None,
        action: str = "rotor_thrusts",
        set: Mapping[str, Any] | None = None,
        initial_spread: Mapping[str, Any] | None = None,
        reward: Callable[..., np.ndarray] | None = None,
        reward_weights: Mapping[str, float] | None = None,
    ):
        self.scenario = _scenario(scenario, set)
        self._core = _uosl.BatchCore(
            self.scenario,
            int(num_envs),
            plant,
            action,
            _spread(initial_spread),
            _weights(reward_weights),
        )
        self.num_envs = int(num_envs)
        lo, hi = self._core.action_bounds()
        self.single_action_space = spaces.Box(np.array(lo), np.array(hi), dtype=np.float64)
        self.single_observation_space = _observation_space()
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_kind = action
        self._reward = reward

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        if seed is not None and not isinstance(seed, (int, np.integer)):
            raise TypeError("seed: one integer (environment i gets seed + i) or None")
        if seed is not None:
            self._np_random, _ = gym.utils.seeding.np_random(int(seed))
            if not (0 <= seed < 2**64):
                raise ValueError(f"seed: {seed} is not a 64-bit unsigned integer")
        return self._core.reset(None if seed is None else int(seed)), {}

    def step(self, actions):
        a = np.ascontiguousarray(actions, dtype=np.float64)
        obs, rewards, terminated, truncated, failures = self._core.step(a)
        if self._reward is not None:
            rewards = np.asarray(self._reward(self, obs, a, rewards), dtype=np.float64)
        infos: dict[str, Any] = {}
        if failures:
            reason = np.full(self.num_envs, None, dtype=object)
            mask = np.zeros(self.num_envs, dtype=bool)
            for i, why in failures:
                reason[i] = why
                mask[i] = True
            infos = {"failure": reason, "_failure": mask}
        return obs, rewards, terminated, truncated, infos


# `import uosl` registers the id already; this keeps `import uosl.envs` alone enough.
_register_envs()
