"""Decode one camera's full clip from each real sample: project reader vs raw PyAV vs the original way.

Run: python benchmarks/bench_io.py [--repeat 15]

(a) raw PyAV: the camera's MP4 bytes already in memory, decoded and converted to RGB arrays
    (the limit of any reader built on FFmpeg);
(b) the original loader's way: read the whole file, SHA-256 it, decode the video with
    imageio (FFmpeg), resize every frame with OpenCV (INTER_AREA) to 48x64;
project: ``robonet.open(path).frames(0)`` (opens the HDF5 file, reads the camera, decodes),
    at full size against (a), and resized to 48x64 inside the decoder against (b).
"""

from __future__ import annotations

import argparse
import hashlib
import io
import statistics

import av
import cv2
import h5py
import imageio.v2 as imageio
import numpy as np
from common import SAMPLES, bar_chart, interleaved_medians, markdown_table, write_results

import robonet

SIZE = (48, 64)


def raw_pyav(data: bytes) -> np.ndarray:
    with av.open(io.BytesIO(data)) as container:
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        return np.stack([f.to_ndarray(format="rgb24") for f in container.decode(stream)])


def original_way(path: str) -> np.ndarray:
    with open(path, "rb") as f:
        buf = f.read()
    hashlib.sha256(buf).hexdigest()
    with h5py.File(io.BytesIO(buf), "r") as h5:
        data = h5["env/cam0_video/frames"][()].tobytes()
    reader = imageio.get_reader(io.BytesIO(data), format="mp4")
    frames = [cv2.resize(im, (SIZE[1], SIZE[0]), interpolation=cv2.INTER_AREA) for im in reader]
    reader.close()
    return np.stack(frames)


def project(path: str, size: tuple[int, int] | None) -> np.ndarray:
    with robonet.open(path) as f:
        return f.frames(0, size=size)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    args = parser.parse_args()
    rows, detail = [], {}
    for path in sorted(SAMPLES.glob("*.hdf5")):
        with h5py.File(path) as h5:
            data = h5["env/cam0_video/frames"][()].tobytes()
        times = interleaved_medians({
            "raw": lambda d=data: raw_pyav(d),
            "full": lambda p=str(path): project(p, None),
            "small": lambda p=str(path): project(p, SIZE),
            "orig": lambda p=str(path): original_way(p),
        }, args.repeat)
        t_raw, t_full, t_small, t_orig = times["raw"], times["full"], times["small"], times["orig"]
        n = len(raw_pyav(data))
        detail[path.name] = {"frames": n, "raw_pyav_ms": t_raw * 1e3, "project_full_ms": t_full * 1e3,
                             "project_48x64_ms": t_small * 1e3, "original_way_ms": t_orig * 1e3,
                             "decode_vs_raw": t_full / t_raw, "speedup_vs_original": t_orig / t_small}
        rows.append([path.name, n, t_raw * 1e3, t_full * 1e3, t_full / t_raw, t_orig * 1e3, t_small * 1e3,
                     t_orig / t_small])
    summary = {
        "decode_vs_raw": statistics.median(d["decode_vs_raw"] for d in detail.values()),
        "speedup_vs_original": statistics.median(d["speedup_vs_original"] for d in detail.values()),
    }
    header = ["file", "frames", "raw PyAV ms", "project ms", "project/raw", "original way ms",
              "project 48x64 ms", "original/project"]
    table = markdown_table(header, rows)
    print(table)
    print(f"\nmedian project/raw = {summary['decode_vs_raw']:.3f}   "
          f"median original/project = {summary['speedup_vs_original']:.2f}x")
    bar_chart("io", [r[0].replace(".hdf5", "") for r in rows],
              {label: [r[col] for r in rows] for label, col in [
                  ("raw PyAV (full size)", 2), ("project (full size)", 3),
                  ("project (48x64)", 6), ("original way (48x64)", 5)]},
              "ms per camera clip (median)")
    notes = ("`project/raw` compares full-size decodes (goal <= 1.2); `original/project` compares the "
             "original's whole-file read + SHA-256 + imageio + OpenCV resize against the project's "
             "decoder-side resize, both to 48x64 (goal >= 5). Medians over runs, then over files.")
    write_results("io", summary, detail, table, notes)


if __name__ == "__main__":
    main()
