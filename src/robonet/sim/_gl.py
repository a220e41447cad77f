"""Pick a headless OpenGL backend before MuJoCo is imported anywhere in the package."""

import os

# EGL through Mesa renders on the CPU with no display; a user's own choice wins.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] in ("egl", "osmesa"):
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])
# Mesa's llvmpipe splits each frame over helper threads; for 64-128 px frames the hand-off
# costs more than it saves (2.5 ms vs 3.1-4.3 ms per Panda frame here), and collection
# workers already use every core.
os.environ.setdefault("LP_NUM_THREADS", "0")
