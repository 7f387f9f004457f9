"""geoplan planner: geometric sub-goal path planning around convex obstacles in 2D and 3D."""
