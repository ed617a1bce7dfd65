"""The built-in controllers, callable from Python like a Python controller:
``c(estimate, reference, t) -> rotor_thrusts``, so a user can wrap them or compare against
them. Each is built from a scenario (its vehicle, its ``[controller]`` options, limits and
believed model) or from a vehicle file alone (the default ``[controller]`` options), with gains
by name (docs/controller.md 5.2)::

    sc = uosl.load_scenario(uosl.bundled_scenario("flight_L012"))
    c = uosl.controllers.Proposed(sc, gains={"k_xi_p": [1.2, 1.2, 1.0]})
    uosl.simulate(sc, controller=c)
    c = uosl.controllers.Pid("assets/vehicles/paper_quad.toml")   # a vehicle file
"""

from __future__ import annotations

import os
from typing import Any, Mapping, Sequence

from . import _toml_text, _uosl

__all__ = ["Backstepping", "Geometric", "Pid", "Proposed"]


class _Builtin:
    kind = ""

    def __init__(
        self,
        scenario: _uosl.Scenario | str | os.PathLike,
        gains: Mapping[str, Sequence[float]] | None = None,
    ):
        """``scenario``: a loaded :class:`uosl.Scenario`, or the path of a scenario file or of a
        vehicle file (the vehicle hovering under the default ``[controller]`` options, at
        their 1 kHz rate). ``gains``: the controller's gains by name, replacing the
        scenario's. A bad file or gain is a :class:`uosl.ConfigError`."""
        sets: dict[str, str] = {}
        if isinstance(scenario, _uosl.Scenario):
            sets = dict(scenario.sets)
            file = scenario.file
        elif isinstance(scenario, (str, os.PathLike)):
            file = os.fspath(scenario)
        else:
            raise TypeError(
                f"{type(self).__name__}: a uosl.Scenario, or the path of a scenario or vehicle "
                f"file, not {type(scenario).__name__}"
            )
        for k, v in (gains or {}).items():
            sets[f"controller.gains.{self.kind}.{k}"] = _toml_text(v)
        if not isinstance(scenario, _uosl.Scenario) or gains:
            scenario = _uosl.controller_scenario(file, list(sets.items()))
        self.scenario = scenario
        self._inner = _uosl.BuiltinController(scenario, self.kind)

    def __call__(self, estimate: Mapping[str, Any], reference: Mapping[str, Any], t: float):
        """The rotor thrusts [N] for this estimate and reference."""
        return self._inner(estimate, reference, t)

    update = __call__

    def reset(self) -> None:
        """Forget internal state (filters, integrators)."""
        self._inner.reset()

    def __repr__(self) -> str:
        return f"uosl.controllers.{type(self).__name__}({self.scenario.name!r})"


class Proposed(_Builtin):
    """The paper's cascade controller (docs/controller.md)."""

    kind = "proposed"


class Backstepping(_Builtin):
    """Offset-agnostic backstepping (docs/baselines.md 1)."""

    kind = "backstepping"


class Geometric(_Builtin):
    """Zeng & Sreenath's geometric controller (docs/baselines.md 2)."""

    kind = "geometric"


class Pid(_Builtin):
    """Cascaded PID (docs/baselines.md 4)."""

    kind = "pid"
