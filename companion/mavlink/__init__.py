"""MAVLink layer: asyncio link and one module per MAVLink micro-service."""
