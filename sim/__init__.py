"""Simulation: stereo rig, MuJoCo renderer, robot drives, sequences, gymnasium env (SPEC §6)."""
