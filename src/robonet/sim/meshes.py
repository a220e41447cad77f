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
_MIN_FACES = 150
_GRID = 150  # well under a pixel at 128 px for a link seen whole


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
    tag = f"{source.resolve()}|{stat.st_size}|{stat.st_mtime_ns}|{keep}|{max_faces}|{_GRID}|{_MIN_FACES}"
    target = cache_dir() / f"{source.stem}-{hashlib.sha1(tag.encode()).hexdigest()[:16]}.stl"
    if not target.exists():
        _simplify(source, target, keep, max_faces)
    return target


def merged(parts: list[tuple[Path, np.ndarray, np.ndarray, np.ndarray]]) -> Path:
    """One cached STL holding every (file, scale, pos, quat) part placed in a common frame."""
    tag = "|".join(f"{p}:{p.stat().st_mtime_ns}:{scale}:{pos}:{quat}"
                   for p, scale, pos, quat in parts)
    target = cache_dir() / f"merged-{hashlib.sha1(tag.encode()).hexdigest()[:16]}.stl"
    if not target.exists():
        import trimesh

        meshes = []
        for path, scale, pos, quat in parts:
            mesh = trimesh.load(path, force="mesh", process=False)
            transform = trimesh.transformations.quaternion_matrix(quat / np.linalg.norm(quat))
            transform[:3, :3] *= np.asarray(scale)  # scale first, then rotate
            transform[:3, 3] = pos
            meshes.append(mesh.apply_transform(transform))
        tmp = target.with_suffix(f".{os.getpid()}.tmp")
        trimesh.util.concatenate(meshes).export(tmp, file_type="stl")
        os.replace(tmp, target)
    return target


def _simplify(source: Path, target: Path, keep: float, max_faces: int) -> None:
    import fast_simplification
    import trimesh

    mesh = trimesh.load(source, force="mesh", process=False)
    # Seams and cracks split vertices, and the simplifier keeps every border it sees (the
    # iiwa's links stop at 11k faces); snapping vertices to a grid of 1/_GRID of the
    # mesh's size first closes them.
    if len(mesh.faces) > _MIN_FACES:
        target_faces = max(min(keep * len(mesh.faces), max_faces), _MIN_FACES)
        step = max(float(np.max(mesh.extents)), 1e-9) / _GRID
        mesh = trimesh.Trimesh(vertices=np.round(mesh.vertices / step) * step,
                               faces=mesh.faces, process=True)
        mesh.update_faces(mesh.nondegenerate_faces())
        mesh.remove_unreferenced_vertices()
        points, faces = fast_simplification.simplify(
            np.asarray(mesh.vertices, dtype=np.float32),
            np.asarray(mesh.faces, dtype=np.int64),
            target_reduction=max(0.0, 1.0 - target_faces / len(mesh.faces)),
        )
        if len(faces) >= 4:
            mesh = trimesh.Trimesh(vertices=points, faces=faces, process=True)
    tmp = target.with_suffix(f".{os.getpid()}.tmp")
    mesh.export(tmp, file_type="stl")
    os.replace(tmp, target)
