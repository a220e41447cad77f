"""Loading robot and gripper MJCF files, with visual meshes swapped for decimated copies."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np

from robonet.sim.exceptions import SimError
from robonet.sim.meshes import decimated, merged

# Fraction of visual-mesh faces kept: docs/original.md measured 90% decimation at ~5x the
# frame rate with no visible change at 64-128 px; a twentieth, capped per mesh (the
# iiwa's links have 100k+ faces each), still looks the same at 96x128.
VISUAL_MESH_KEEP = 0.05
VISUAL_MESH_MAX_FACES = 1200

# Geom groups: the renderer shows 0-2; collision shapes go to 3 so they stay invisible.
COLLISION_GROUP = 3
# contype/conaffinity bits: the robot collides with the world but not with itself, which
# the robosuite models do not need and which costs contact checks.
ROBOT_CONTYPE, WORLD_CONTYPE = 2, 1


def robosuite_assets() -> Path:
    """The ``models/assets`` folder of the installed robosuite wheel (its files only)."""
    spec = importlib.util.find_spec("robosuite")
    if spec is None or spec.origin is None:
        raise SimError(
            "robosuite model files not found: pip install --no-deps robosuite==1.5.2"
        )
    return Path(spec.origin).parent / "models" / "assets"


def load_part(xml: Path) -> mujoco.MjSpec:
    """Load a robot or gripper file, decimating its visual meshes (cached on disk)."""
    spec = mujoco.MjSpec.from_file(str(xml))
    # robosuite writes radians everywhere but declares it only in some files (it merges
    # them into a radian world); MJCF's default would read the rest as degrees.
    spec.compiler.degree = False
    prepare_part(spec, xml.parent / (spec.meshdir or ""))
    return spec


def prepare_part(spec: mujoco.MjSpec, meshdir: Path | None = None) -> None:
    """Hide collision shapes, set the robot's contact bits, swap in decimated meshes."""
    visual_meshes = set()
    for geom in spec.geoms:
        if geom.contype == 0 and geom.conaffinity == 0:
            if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                visual_meshes.add(geom.meshname)
            continue
        geom.group = COLLISION_GROUP
        geom.contype, geom.conaffinity = ROBOT_CONTYPE, WORLD_CONTYPE
    if meshdir is None:
        return
    # Absolute paths: a part attached to another spec would resolve relative ones
    # against the other file's folder.
    for mesh in spec.meshes:
        if not mesh.file:
            continue
        source = meshdir / mesh.file
        if mesh.name in visual_meshes:
            source = decimated(source, VISUAL_MESH_KEEP, VISUAL_MESH_MAX_FACES)
        mesh.file = str(source)
    for texture in spec.textures:
        if texture.file:
            texture.file = str(meshdir / texture.file)
    _merge_visuals(spec)


def _merge_visuals(spec: mujoco.MjSpec) -> None:
    """Fuse each body's visual meshes of one look into one mesh.

    robosuite splits links into up to 17 meshes, one per colour patch; on a CPU
    rasteriser each draw call costs about as much as a thousand triangles (a Panda frame:
    1.4-2.0 ms with its 53 visual geoms, 1.0 ms with one per link).
    """
    groups: dict[tuple, list[mujoco.MjsGeom]] = {}
    for geom in spec.geoms:
        if (geom.contype or geom.conaffinity or geom.type != mujoco.mjtGeom.mjGEOM_MESH
                or geom.alt.type != mujoco.mjtOrientation.mjORIENTATION_QUAT):
            continue
        groups.setdefault((geom.parent.name, geom.group, *_look(spec, geom)), []).append(geom)
    for n, geoms in enumerate(g for g in groups.values() if len(g) > 1):
        parts = [(Path(spec.mesh(g.meshname).file), np.array(spec.mesh(g.meshname).scale),
                  np.array(g.pos), np.array(g.quat)) for g in geoms]
        mesh = spec.add_mesh(name=f"merged{n}_{geoms[0].parent.name}", file=str(merged(parts)))
        keep = geoms[0]
        keep.meshname, keep.pos, keep.quat = mesh.name, (0, 0, 0), (1, 0, 0, 0)
        for geom in geoms[1:]:
            spec.delete(geom)


def _look(spec: mujoco.MjSpec, geom: mujoco.MjsGeom) -> tuple:
    """What a geom's surface looks like: its colour, or its material's colour and shine."""
    if not geom.material:
        return (tuple(np.round(geom.rgba, 4)),)
    material = spec.material(geom.material)
    if any(material.textures):
        return (geom.material,)
    return (tuple(np.round(material.rgba, 4)), round(material.specular, 3),
            round(material.shininess, 3), round(material.reflectance, 3))
