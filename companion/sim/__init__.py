"""Simulated vehicle: a real MAVLink endpoint with ArduPilot's identity and habits."""
