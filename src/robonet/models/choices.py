"""The names a config may choose among, importable without torch: the command line builds
its options from configs before anything is computed."""

LOSS_NAMES = ("l1", "l2", "pyramid_l1")  # robonet.models.losses.LOSSES
PRECISIONS = ("auto", "fp32", "bf16")  # robonet.models.precision
