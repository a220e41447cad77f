"""Training recipes as configs: the exact runs the benchmarks make, in one place."""

from __future__ import annotations

from robonet.train.config import TrainConfig

# The pushing video model of benchmarks/bench_train.py: ``base`` (coarse-to-fine flow linear in
# the action, actions in exploration-std units, an unwarped previous-frame source: its
# defaults), the pyramid L1 loss plus the tool's and the object's designated pixels carried
# where the simulator says they went (0.05 per pixel of error), 10 predicted frames per clip,
# scheduled sampling over a wall-clock budget, precision chosen by the machine. Data and
# budget are the caller's (docs/models.md, "Learning motion").
PUSH_RECIPE = TrainConfig(model="base", load_T=12, img_size=(48, 64), batch_size=16, lr=1e-3, loss="pyramid_l1",
                          track_weight=0.05, schedule_k=100.0, precision="auto", cache=True, steps=10**7,
                          val_every=500, checkpoint_every=200, gif_every=2000, seed=0)
