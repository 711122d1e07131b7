"""Planners: configuration space, Dijkstra, OMPL, trajectories, path safety (SPEC §9)."""
