"""Small trajectory files built to attack the reader and the hub, and what must stop each.

Each attack spoils a good RoboNet file in place (h5py, ``r+``). ``"read"`` attacks must make
``robonet.read`` raise a :class:`FormatError` naming the file and the problem, before it
allocates what the file declares; ``"qc"`` attacks are readable files whose values must not
reach the catalog or a storage path, so the hub's checks must refuse them. The tests spoil
the real samples; ``benchmarks/bench_hostile.py`` sends them to a live hub.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass

import h5py
import numpy as np


@dataclass(frozen=True)
class Attack:
    spoil: Callable[[h5py.File], None]
    stopped_by: str  # "read" or "qc"
    problem: str  # a fragment of the error or failed check's detail that must name it


def _replace(h5: h5py.File, name: str, **dataset: object) -> None:
    del h5[name]
    h5.create_dataset(name, **dataset)


def _steps(h5: h5py.File) -> int:
    return int(h5["env/state"].shape[0])


def _unstored_actions(h5: h5py.File) -> None:
    # Declares 1.6 GB with nothing written (the fill value only): a few KB on disk.
    _replace(h5, "env/state", shape=(_steps(h5), 4 * 10**7), dtype="f4")


def _too_many_steps(h5: h5py.File) -> None:
    _replace(h5, "env/state", shape=(5 * 10**7, 5), dtype="f8")
    _replace(h5, "policy/actions", shape=(5 * 10**7 - 1, 2), dtype="f4")


def _frame_shape(value: object) -> Callable[[h5py.File], None]:
    def spoil(h5: h5py.File) -> None:
        h5["env/cam0_video/frames"].attrs["shape"] = value
    return spoil


def _big_misc(h5: h5py.File) -> None:
    h5.require_group("misc").create_dataset("blob", data=np.zeros(3 * 2**20, np.uint8), compression="gzip")


def _short_actions(h5: h5py.File) -> None:
    _replace(h5, "policy/actions", data=np.zeros((9, h5["policy/actions"].shape[1]), np.float32))


def _huge_T(h5: h5py.File) -> None:
    h5["env/cam0_video/frames"].attrs["T"] = np.int64(10**12)


def _many_cameras(h5: h5py.File) -> None:
    h5["env"].attrs["n_cams"] = np.int64(10**9)


def _misc(name: str, value: object) -> Callable[[h5py.File], None]:
    def spoil(h5: h5py.File) -> None:
        misc = h5.require_group("misc")
        if name in misc:
            del misc[name]
        misc.create_dataset(name, data=value)
    return spoil


def _metadata(name: str, value: object) -> Callable[[h5py.File], None]:
    def spoil(h5: h5py.File) -> None:
        h5["metadata"].attrs[name] = value
    return spoil


ATTACKS: dict[str, Attack] = {
    "unstored_state": Attack(_unstored_actions, "read", "env/state declares"),
    "too_many_steps": Attack(_too_many_steps, "read", "env/state declares 50000000 steps"),
    "huge_frame_shape": Attack(_frame_shape(np.array([200000, 64, 3])), "read", "attribute 'shape' (200000, 64, 3)"),
    "text_frame_shape": Attack(_frame_shape("abc"), "read", "attribute 'shape' is 'abc'"),
    "big_misc": Attack(_big_misc, "read", "misc/blob declares 3.0 MB"),
    "actions_disagree_with_T": Attack(_short_actions, "read", "policy/actions has 9 rows"),
    "huge_T": Attack(_huge_T, "read", "attribute T=1000000000000"),
    "many_cameras": Attack(_many_cameras, "read", "n_cams"),
    "forged_sha256": Attack(_misc("sha256", "../../secret"), "qc", "'sha256' clashes"),
    "forged_path": Attack(_misc("path", "/etc/passwd"), "qc", "'path' clashes"),
    "complex_metadata": Attack(_metadata("lab_note", np.complex128(1 + 2j)), "qc", "lab_note"),
    "text_frame_dim": Attack(_misc("frame_dim", "abc"), "qc", "frame_dim"),
}


def hostile_bytes(name: str, source: bytes) -> bytes:
    """The bytes of good file ``source`` spoiled by attack ``name`` (a key of :data:`ATTACKS`)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "hostile.hdf5")
        with open(path, "wb") as f:
            f.write(source)
        with h5py.File(path, "r+") as h5:
            ATTACKS[name].spoil(h5)
        with open(path, "rb") as f:
            return f.read()
