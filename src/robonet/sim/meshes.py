"""Decimated copies of visual meshes, made at first use and cached on disk.

Rendering on Mesa's CPU rasteriser costs time per triangle, and the robosuite visual
meshes carry 100k-250k triangles per robot; at 64-128 px a tenth of them looks the same.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

# Meshes smaller than this are cheap already; simplifying them only risks holes.
_MIN_FACES = 400


def cache_dir() -> Path:
    """Where decimated meshes live: ``$ROBONET_CACHE/meshes`` or ``~/.cache/robonet/meshes``."""
    root = os.environ.get("ROBONET_CACHE") or Path.home() / ".cache" / "robonet"
    path = Path(root) / "meshes"
    path.mkdir(parents=True, exist_ok=True)
    return path


def decimated(source: str | Path, keep: float, max_faces: int) -> Path:
    """Path of ``source`` simplified to about ``keep`` of its faces and at most about
    ``max_faces`` (binary STL, cached)."""
    source = Path(source)
    stat = source.stat()
    tag = f"{source.resolve()}|{stat.st_size}|{stat.st_mtime_ns}|{keep}|{max_faces}"
    target = cache_dir() / f"{source.stem}-{hashlib.sha1(tag.encode()).hexdigest()[:16]}.stl"
    if not target.exists():
        _simplify(source, target, keep, max_faces)
    return target


def _simplify(source: Path, target: Path, keep: float, max_faces: int) -> None:
    import fast_simplification
    import trimesh

    mesh = trimesh.load(source, force="mesh", process=False)
    # UV and normal seams split vertices; merged, the simplifier sees one closed surface
    # instead of many patches it must keep the borders of.
    mesh = trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.faces, process=True)
    if len(mesh.faces) > _MIN_FACES:
        kept = min(keep, max(max_faces, _MIN_FACES) / len(mesh.faces))
        points, faces = fast_simplification.simplify(
            np.asarray(mesh.vertices, dtype=np.float32),
            np.asarray(mesh.faces, dtype=np.int64),
            target_reduction=1.0 - kept,
        )
        if len(faces) >= 4:
            mesh = trimesh.Trimesh(vertices=points, faces=faces, process=True)
    tmp = target.with_suffix(f".{os.getpid()}.tmp")
    mesh.export(tmp, file_type="stl")
    os.replace(tmp, target)
