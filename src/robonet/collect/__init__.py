"""Robot-agnostic data collection: robot interface, bounds, exploration policies, recorder.

Nothing here knows about a simulator: a lab plugs a real arm in by subclassing
:class:`Robot`.
"""

from robonet.collect.bounds import Bounds
from robonet.collect.policies import (
    Autograsp,
    CorrelatedPolicy,
    GaussianPolicy,
    Observation,
    Policy,
    PolicyConfig,
    RandomGripperFlips,
    default_policy,
)
from robonet.collect.recorder import RecordConfig, record, record_file
from robonet.collect.robot import GRIPPER_CLOSE, GRIPPER_OPEN, Robot, binarize_gripper

__all__ = [
    "GRIPPER_CLOSE",
    "GRIPPER_OPEN",
    "Autograsp",
    "Bounds",
    "CorrelatedPolicy",
    "GaussianPolicy",
    "Observation",
    "Policy",
    "PolicyConfig",
    "RandomGripperFlips",
    "RecordConfig",
    "Robot",
    "binarize_gripper",
    "default_policy",
    "record",
    "record_file",
]
