"""tdetsm: time-delay-estimation and terminal-sliding-mode control of robot arms, simulated.

from tdetsm_cli import load_scenario, simulate
result = simulate(load_scenario("sim-two"), controller="tsm")
result.rms()        # rad, per joint, true error over the trajectory
"""

import importlib

from .errors import RobotError, ScenarioError, SimulationDiverged, TdetsmError, UserInputError

# The rest is imported on first use (``tdetsm_cli.simulate``, ``from tdetsm_cli import ...``):
# the package itself loads neither numpy nor Pinocchio, and the CLI starts fast.
_LAZY = {
    "CONTROLLERS": "control.controllers",
    "Gains": "control.controllers",
    "TDEController": "control.controllers",
    "Robot": "model.robots",
    "known_robots": "model.robots",
    "load_robot": "model.robots",
    "Scenario": "scenario.scenarios",
    "list_scenarios": "scenario.scenarios",
    "load_scenario": "scenario.scenarios",
    "SimulationResult": "loop.simulation",
    "run_controllers": "loop.engines",
    "simulate": "loop.engines",
    "simulate_batch": "loop.engines",
    "Exported": "export",
    "export_law": "export",
}

__all__ = [
    "CONTROLLERS",
    "Exported",
    "Gains",
    "Robot",
    "RobotError",
    "Scenario",
    "ScenarioError",
    "SimulationDiverged",
    "SimulationResult",
    "TDEController",
    "TdetsmError",
    "UserInputError",
    "export_law",
    "known_robots",
    "list_scenarios",
    "load_robot",
    "load_scenario",
    "run_controllers",
    "simulate",
    "simulate_batch",
]
__version__ = "0.1.0"


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    globals()[name] = value  # once: later lookups do not come here
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
