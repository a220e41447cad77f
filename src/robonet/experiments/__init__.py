"""The paper's transfer experiments in the simulated lab: specs, a cached resumable runner,
and the report (``robonet experiment``)."""
