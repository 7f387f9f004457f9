"""The complete fallback behind the sub-goal search: a proof of enclosure or a path, in 2D and 3D."""
