"""The built-in controllers, callable from Python like a Python controller:
``c(estimate, reference, t) -> rotor_thrusts``, so a user can wrap them or compare against
them. Each is built from a scenario (its vehicle, its ``[controller]`` options, limits and
believed model) with gains by name (docs/controller.md 5.2)::

    sc = uosl.load_scenario(uosl.bundled_scenario("flight_L012"))
    c = uosl.controllers.Proposed(sc, gains={"k_xi_p": [1.2, 1.2, 1.0]})
    uosl.simulate(sc, controller=c)
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from . import _uosl, load_scenario

__all__ = ["Backstepping", "Geometric", "Pid", "Proposed"]


class _Builtin:
    kind = ""

    def __init__(self, scenario: _uosl.Scenario, gains: Mapping[str, Sequence[float]] | None = None):
        if not isinstance(scenario, _uosl.Scenario):
            scenario = load_scenario(scenario)
        if gains:
            sets = dict(scenario.sets)
            sets.update({f"controller.gains.{self.kind}.{k}": list(v) for k, v in gains.items()})
            scenario = load_scenario(scenario.file, set=sets)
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
