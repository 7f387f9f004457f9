"""Simulated vehicle: a real MAVLink endpoint with ArduPilot's identity and habits."""

from companion.sim.faults import Faults
from companion.sim.mission_server import MissionServerConfig
from companion.sim.vehicle import DEFAULT_HOME, SimConfig, SimVehicle

__all__ = ["DEFAULT_HOME", "Faults", "MissionServerConfig", "SimConfig", "SimVehicle"]
