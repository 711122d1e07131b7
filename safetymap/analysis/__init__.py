"""See the module docstrings; the interface of this step is in ``base``."""
