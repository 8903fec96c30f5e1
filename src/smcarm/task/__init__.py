"""Tasks: tool waypoints, their joint trajectories, payload events, obstacles, and a
task's cycle time and energy."""
