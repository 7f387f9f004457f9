"""Planning a mission on the companion: vehicle limits (`limits`), the seam to the planner (`leg_planner`), the
planned mission (`mission`) and the fixed wing lead points (`flyby`)."""
