"""Real autopilot software-in-the-loop: start ArduPilot SITL instances and fly them as a ground station.

Used by the end-to-end tests, the flight benchmark and `companion demo --sitl DIR`.
"""
