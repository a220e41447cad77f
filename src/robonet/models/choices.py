"""The names a config may choose among, and the defaults an option shows, importable without
torch: the command line builds its options before anything is computed."""

LOSS_NAMES = ("l1", "l2", "pyramid_l1")  # robonet.models.losses.LOSSES
PRECISIONS = ("auto", "fp32", "bf16")  # robonet.models.precision
# Pixels round an object's step that move with it (robonet.models.compositing.composite_objects):
# an object at 48x64 from the pushing cameras is 4-8 pixels across.
OBJECT_RADIUS = 3.0
