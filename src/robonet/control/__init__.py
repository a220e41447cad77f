"""Closed-loop control in the simulated lab: tasks, policies behind a common episode runner,
and the control benchmarks (``robonet bench push`` and ``robonet bench reach``)."""
