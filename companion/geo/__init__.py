"""Geography: geodesy (`geodesy`) and the fence, from items to zones (`fence_items`), their polygon geometry
(`fence_geometry`) and the planner world (`fence_world`). numpy and `planner.geometry` only (no fcl)."""
