"""The land-vehicle drive simulator: segment tables, truth, sensor error models, GNSS reference."""

from fuzzynav.sim.drive import SimulatedDrive, SimulationSettings, simulate
from fuzzynav.sim.grades import GRADES, SensorGrade
from fuzzynav.sim.scenarios import SCENARIOS, named_scenario
from fuzzynav.sim.segments import SEGMENT_KINDS, Scenario, Segment, load_scenario
from fuzzynav.sim.vehicles import VEHICLES, Vehicle

__all__ = [
    "GRADES",
    "SCENARIOS",
    "SEGMENT_KINDS",
    "VEHICLES",
    "Scenario",
    "Segment",
    "SensorGrade",
    "SimulatedDrive",
    "SimulationSettings",
    "Vehicle",
    "load_scenario",
    "named_scenario",
    "simulate",
]
