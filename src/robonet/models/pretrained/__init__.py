"""Checkpoints shipped with the package; load them with :func:`robonet.models.pretrained`.

``push-base.pt``: ``base`` trained by ``benchmarks/bench_train.py --ship`` (the recipe is
``robonet.train.recipes.PUSH_RECIPE``) on pushing-rich exploration in the simulated lab.
"""
