"""Closed-loop control in the simulated lab: tasks, policies behind a common episode runner,
and the control benchmarks (``robonet bench control`` and ``robonet bench reach``)."""
