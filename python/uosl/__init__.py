"""uosl: a quadrotor UAV carrying an off-center slung load, for Python.

The simulator is the Rust one (``uosl._uosl``): scenarios are read and validated by the same
code as the ``uosl`` command line, and runs come from the same composition root, so a run here
is the run the CLI makes, number for number.

    import uosl
    sc = uosl.load_scenario("assets/scenarios/flight_L012.toml", set={"plant.kind": "analytic"})
    result = uosl.simulate(sc)
    result.trajectory["alpha"]        # numpy array, radians
    result.metrics["swing_rms_beta_deg"]
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ._uosl import BuiltinController, ConfigError, Scenario, SimulationError, Simulator
from ._uosl import load_scenario as _load_scenario
from ._uosl import simulate as _simulate
from ._assets import assets_dir, bundled_scenario, bundled_sweep

__all__ = [
    "assets_dir",
    "bundled_scenario",
    "bundled_sweep",
    "controllers",
    "sweep",
    "BuiltinController",
    "ConfigError",
    "Scenario",
    "SimulationError",
    "Simulator",
    "SimulationResult",
    "load_scenario",
    "simulate",
]


def _toml_text(value: Any) -> str:
    """A Python value as the TOML text `--set` takes (`0.1`, `[1, 2, 3]`, `true`, `literal`)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return repr(float(value)) if isinstance(value, (float, np.floating)) else str(int(value))
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_text(v) for v in value) + "]"
    if isinstance(value, str):
        return value
    raise ConfigError(f"set: cannot write {value!r} ({type(value).__name__}) as a scenario value")


def load_scenario(path: str | os.PathLike, set: Mapping[str, Any] | None = None) -> Scenario:
    """Reads and validates a scenario file (and its vehicle file).

    ``set`` edits fields first, as the CLI's ``--set KEY=VALUE``: dotted keys, values as Python
    numbers, lists, booleans or strings. Raises :class:`ConfigError` (a ``ValueError``) naming
    the file, the field and the reason.
    """
    sets = [(str(k), _toml_text(v)) for k, v in (set or {}).items()]
    return _load_scenario(os.fspath(path), sets)


@dataclass
class SimulationResult:
    """A finished run: every recorded column by its ``trajectory.csv`` name, and the metrics."""

    trajectory: dict[str, np.ndarray]
    metrics: dict[str, Any]

    def to_pandas(self):
        """The trajectory as a pandas DataFrame (needs pandas)."""
        import pandas as pd  # optional dependency

        return pd.DataFrame(self.trajectory)


def simulate(
    scenario: Scenario,
    plant: str | None = None,
    controller: Any = None,
    out: str | os.PathLike | None = None,
) -> SimulationResult:
    """Runs ``scenario`` to its end on ``plant`` (``"rapier"`` or ``"analytic"``, default the
    scenario's).

    ``controller`` replaces the scenario's: a built-in one by name (``"proposed"``,
    ``"backstepping"``, ``"geometric"``, ``"pid"``), or a Python callable
    ``controller(estimate, reference, t) -> rotor_thrusts`` (or an object with ``update``),
    called at the scenario's controller rate inside the Rust loop, behind the scenario's
    sensors, with its reference, disturbances and motors. ``estimate`` and ``reference`` are
    dicts of float64 arrays (radians, SI units). An exception the callable raises stops the run
    and is raised here. With ``out``, also writes the CLI's ``trajectory.csv`` and
    ``metrics.json`` into that directory as the CLI does: as a whole, with its
    ``manifest.json``, refusing a directory uosl did not write (built-in controllers only).
    Raises :class:`SimulationError` if the run stops early."""
    if controller is not None and not isinstance(controller, str):
        call = getattr(controller, "update", controller)
        if not callable(call):
            raise TypeError("controller: a name, a callable, or an object with update()")
        if out is not None:
            raise ValueError("out: only a run of a built-in controller is written (a Python "
                             "controller's run is returned: write its trajectory yourself)")
        columns, metrics = _simulate(scenario, plant, None, None, call)
        return SimulationResult(trajectory=dict(columns), metrics=json.loads(metrics))
    columns, metrics = _simulate(
        scenario, plant, controller, None if out is None else os.fspath(out)
    )
    return SimulationResult(trajectory=dict(columns), metrics=json.loads(metrics))


from . import controllers  # noqa: E402  (needs load_scenario above)
from ._sweep import sweep  # noqa: E402


def _register_envs() -> None:
    """Registers ``uosl/SlungLoad-v0`` with gymnasium when it is installed, so that
    ``gym.make("uosl/SlungLoad-v0")`` works after a plain ``import uosl``, as gymnasium packages
    do (the environment's module is imported only when one is made)."""
    try:
        import gymnasium
    except ImportError:
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="uosl.envs:SlungLoadEnv")


ENV_ID = "uosl/SlungLoad-v0"
"""The gymnasium id of :class:`uosl.envs.SlungLoadEnv`."""
_register_envs()
