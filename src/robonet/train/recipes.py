"""Training recipes that are known to work, as configs: the exact runs behind shipped models."""

from __future__ import annotations

from robonet.train.config import TrainConfig

# The video model for pushing (``pretrained("push-base")``): ``base`` with coarse-to-fine flow
# (its default), the pyramid L1 loss, 10 predicted frames per clip, scheduled sampling over a
# wall-clock budget, precision chosen by the machine. Data and budget are the caller's
# (benchmarks/bench_train.py: pushing-rich exploration, 60 minutes).
PUSH_RECIPE = TrainConfig(model="base", load_T=12, img_size=(48, 64), batch_size=16, lr=1e-3, loss="pyramid_l1",
                          schedule_k=100.0, precision="auto", cache=True, steps=10**7, val_every=500,
                          checkpoint_every=200, gif_every=2000, seed=0)
