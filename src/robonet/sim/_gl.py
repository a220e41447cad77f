"""Pick a headless OpenGL backend before MuJoCo is imported anywhere in the package."""

import os

# EGL through Mesa renders on the CPU with no display; a user's own choice wins.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] in ("egl", "osmesa"):
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
