"""Plan files: QGroundControl `.plan` and Mission Planner `.waypoints` (`plans`)."""
