"""The on-disk standard: trajectory object, HDF5 read/write, video codec."""

from robonet.format.exceptions import FormatError, RoboNetError, ValidationError, VideoError
from robonet.format.hdf5 import TrajectoryFile, iter_files, open, read
from robonet.format.trajectory import FILE_VERSION, MANDATORY_METADATA, Trajectory
from robonet.format.writer import write

__all__ = [
    "FILE_VERSION",
    "MANDATORY_METADATA",
    "FormatError",
    "RoboNetError",
    "Trajectory",
    "TrajectoryFile",
    "ValidationError",
    "VideoError",
    "iter_files",
    "open",
    "read",
    "write",
]
