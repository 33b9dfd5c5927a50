"""tdetsm: time-delay-estimation and terminal-sliding-mode control of robot arms, simulated.

    from tdetsm_cli import load_scenario, simulate
    result = simulate(load_scenario("sim-two"), controller="tsm")
    result.rms()        # rad, per joint, true error over the trajectory
"""

from .controllers import CONTROLLERS, Gains, TDEController
from .errors import RobotError, ScenarioError, SimulationDiverged, TdetsmError, UserInputError
from .robots import Robot, known_robots, load_robot
from .scenarios import Scenario, list_scenarios, load_scenario
from .simulation import SimulationResult, run_controllers, simulate
from .batch import simulate_batch

__all__ = [
    "CONTROLLERS", "Gains", "TDEController", "RobotError", "ScenarioError", "SimulationDiverged",
    "TdetsmError", "UserInputError", "Robot", "known_robots", "load_robot", "Scenario",
    "list_scenarios", "load_scenario", "SimulationResult", "run_controllers", "simulate",
    "simulate_batch",
]
__version__ = "0.1.0"
