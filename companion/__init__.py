"""geoplan companion: the onboard MAVLink service that plans missions around the geofence."""
