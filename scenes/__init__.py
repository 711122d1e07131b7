"""Scenes: spec, primitives, library, generator, exports and analytic ground truth (SPEC §4, §5)."""
