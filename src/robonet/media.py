"""Frames people look at: GIF, MP4 and PNG strips of (T, H, W, 3) uint8 RGB arrays."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from PIL import Image

from robonet.atomic import atomic_path
from robonet.errors import ConfigError
from robonet.format.video import DEFAULT_FPS, encode_mp4


def save_gif(frames: np.ndarray, path: str | os.PathLike, fps: int = DEFAULT_FPS) -> Path:
    """Write frames as a looping GIF.

    Each frame gets its own 256 colours by octree: PIL's default (median cut) splits colours by
    how many pixels have them, and folded the few pixels of a marker (a goal, a designated
    pixel) into the shades around them, so the markers came out grey."""
    images = [Image.fromarray(np.ascontiguousarray(f)).quantize(256, method=Image.Quantize.FASTOCTREE)
              for f in frames]
    with atomic_path(path, ".gif") as tmp:
        images[0].save(tmp, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return Path(path)


STRIP_FRAMES = 10  # a PNG strip wider than this is too small to read


def png_strip(frames: np.ndarray, max_frames: int = STRIP_FRAMES) -> np.ndarray:
    """Up to ``max_frames`` evenly spaced frames side by side, as one (H, n*W, 3) image."""
    index = np.unique(np.linspace(0, len(frames) - 1, min(max_frames, len(frames))).round().astype(int))
    return np.concatenate(list(frames[index]), axis=1)


def save_png(image: np.ndarray, path: str | os.PathLike) -> Path:
    with atomic_path(path, ".png") as tmp:
        Image.fromarray(np.ascontiguousarray(image)).save(tmp)
    return Path(path)


def grid_video(rows: list[list[np.ndarray]], gap: int = 2) -> np.ndarray:
    """Clips (T, H, W, 3) laid out as a grid, frame by frame: (T, rows*H, cols*W, 3) with white gaps."""
    t, h, w, _ = rows[0][0].shape
    cols = max(len(r) for r in rows)
    out = np.full((t, len(rows) * (h + gap) - gap, cols * (w + gap) - gap, 3), 255, np.uint8)
    for i, row in enumerate(rows):
        for j, clip in enumerate(row):
            out[:, i * (h + gap) : i * (h + gap) + h, j * (w + gap) : j * (w + gap) + w] = clip[:t]
    return out


def save_frames(frames: np.ndarray, path: str | os.PathLike, fps: int = DEFAULT_FPS) -> Path:
    """Write frames by the file's suffix: .gif, .mp4 (H.264) or .png (a strip of frames)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".gif":
        return save_gif(frames, path, fps)
    if suffix == ".mp4":
        even = frames[:, : frames.shape[1] // 2 * 2, : frames.shape[2] // 2 * 2]
        with atomic_path(path) as tmp:
            Path(tmp).write_bytes(encode_mp4(even, fps))
        return Path(path)
    if suffix == ".png":
        return save_png(png_strip(frames), path)
    raise ConfigError(f"{path}: unknown output type {suffix!r} (use .gif, .mp4 or .png)")


def draw_points(frame: np.ndarray, points: np.ndarray, colour: tuple[int, int, int], radius: int = 1) -> np.ndarray:
    """A copy of ``frame`` with a filled square of side ``2 * radius + 1`` at each (row, col)
    of ``points`` (N, 2); points off the frame are skipped."""
    out = frame.copy()
    h, w = out.shape[:2]
    for r, c in np.round(np.asarray(points, dtype=np.float64).reshape(-1, 2)).astype(int):
        if 0 <= r < h and 0 <= c < w:
            out[max(r - radius, 0) : r + radius + 1, max(c - radius, 0) : c + radius + 1] = colour
    return out
