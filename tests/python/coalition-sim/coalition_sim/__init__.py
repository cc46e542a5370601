"""coalition_sim: scripted disaster scenarios against coalition_node.

- `Simulation`: the node (a subprocess), a living simulated fleet (`World`:
  robots drive to their targets, drain their battery, work their sub-tasks,
  and the simulator reports COMPLETED / FAILED) and the `Record` of the play.
- `TaskSpec` / `SubTaskSpec`: a task request plus each sub-task's work duration.
- `Scenario`: a YAML scenario file (docs/scenarios.md); `Player` plays its
  timeline; `expectations` checks it; `report` writes the report.
- `fleet(...)`: robots from problem.md's generator.
Built on the rclpy harness of tests/python/harness (installed alongside).
"""

from harness.fleet import Robot, generate_robots as fleet

from . import report
from .expectations import Expectation, Result, check_all
from .model import BatteryModel
from .player import Player
from .record import Answer, Event, Record
from .scenario import Scenario
from .simulation import Simulation
from .spec import ScenarioError
from .taskspec import SubTaskSpec, TaskSpec
from .world import World

__all__ = ["report", "Robot", "fleet", "Expectation", "Result", "check_all", "BatteryModel", "Player", "Answer",
           "Event",
           "Record", "Scenario", "Simulation", "ScenarioError", "SubTaskSpec", "TaskSpec", "World"]
