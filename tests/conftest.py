"""Suite-wide settings: headless rendering through EGL unless the caller chose."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
