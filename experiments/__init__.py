"""Experiments reproducing and extending the dissertation's evaluation (SPEC §10)."""
