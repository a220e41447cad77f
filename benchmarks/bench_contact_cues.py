"""What tells whether a step moves the object: where the tool is, or whether the object already moves?

Run: python benchmarks/bench_contact_cues.py --data DIR[,DIR...] [--files 400] [--noise 0,1,2]

The contact gate of round 13 (docs/models.md) reads pixels and features, and learns contact
only weakly (closed-loop ROC AUC 0.70). This measures what simpler cues, taken true from the
simulator, could reach at best. From pushing data (the first camera, 48x64), each step where
the tool and the first object are tracked in the image at both ends and at the step before
is labelled moved when the object's pixel moved more than ``GATE_MOVED_PX``. The cues:
- geometry: the object's offset from the tool and their distance, the tool's motion in the
  step and its component towards the object; in the image (pixels, with ``--noise`` pixels of
  Gaussian error on every position, as a model's tracking error would add) and in the world
  (the tool's and the object's centres in centimetres: what the camera's missing depth costs);
- history: how far the object's pixel moved in the step before;
- both.
A small network fitted on 80% of the files predicts the label from each set of cues, scored
by ROC AUC on the other 20%. The onset rows fit and score geometry only on the steps whose
object was still in the step before: can where the tool is call the steps where contact
begins? Writes benchmarks/results/contact_cues.json and docs/benchmarks/contact_cues.md.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import torch
from common import markdown_table, roc_auc, trajectory_files, write_results
from torch import nn

import robonet.format.hdf5 as hdf5
from robonet.data.tracks import pixel_tracks
from robonet.flags import comma_list
from robonet.progress import progress_bar
from robonet.train.config import GATE_MOVED_PX

SIZE = (48, 64)


def steps_of(path: Path) -> dict[str, np.ndarray] | None:
    """A file's usable steps t (tracked at t-1, t and t+1): ``pixels`` and ``world`` (S, 3, 2, D)
    positions of the tool and the object at t-1, t, t+1 (pixels; centimetres), and ``moved`` (S,)."""
    with hdf5.open(path) as f:
        tracks = pixel_tracks(f, SIZE)
        if tracks is None:
            return None
        pixels, valid = tracks[0][:, 0, :2], tracks[1][:, 0, :2]  # the first camera: the tool, the first object
        seen = valid.all(-1)  # an object is tracked only where the file has its poses
        t = np.flatnonzero(seen[:-2] & seen[1:-1] & seen[2:]) + 1
        if not len(t):
            return None
        world = 100 * np.stack([f.env_array("eef_pose")[:, :3], f.env_array("object_poses")[:, 0, :3]], axis=1)
    window = np.stack([t - 1, t, t + 1], axis=1)  # (S, 3)
    moved = np.linalg.norm(pixels[t + 1, 1] - pixels[t, 1], axis=-1) > GATE_MOVED_PX
    after_still = np.linalg.norm(pixels[t, 1] - pixels[t - 1, 1], axis=-1) <= GATE_MOVED_PX
    return {"pixels": pixels[window], "world": world[window], "moved": moved, "after_still": after_still}


def cues(positions: np.ndarray, kind: str) -> np.ndarray:
    """(S, K) cues of ``kind`` (geometry, history or both) from positions (S, 3, 2, D)."""
    before, now, after = positions[:, 0], positions[:, 1], positions[:, 2]
    offset = now[:, 1] - now[:, 0]
    distance = np.linalg.norm(offset, axis=-1, keepdims=True)
    motion = after[:, 0] - now[:, 0]
    towards = (motion * offset).sum(-1, keepdims=True) / np.maximum(distance, 1e-3)
    geometry = np.concatenate([offset, distance, motion, towards], axis=-1)
    history = np.linalg.norm(now[:, 1] - before[:, 1], axis=-1, keepdims=True)
    chosen = {"geometry": [geometry], "history": [history], "both": [geometry, history]}[kind]
    return np.concatenate(chosen, axis=-1).astype(np.float32)


def fit_auc(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray, test_y: np.ndarray,
            seed: int = 0) -> float:
    """ROC AUC on the test set of a two-layer network fitted (full batch, Adam) on the train set."""
    torch.manual_seed(seed)
    scale = train_x.std(0) + 1e-6
    net = nn.Sequential(nn.Linear(train_x.shape[1], 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(), nn.Linear(64, 1))
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    x, y = torch.from_numpy(train_x / scale), torch.from_numpy(train_y.astype(np.float32))
    for _ in range(1500):
        loss = nn.functional.binary_cross_entropy_with_logits(net(x).squeeze(-1), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        scores = net(torch.from_numpy(test_x / scale)).squeeze(-1).numpy()
    return roc_auc(scores, test_y)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=comma_list, required=True, help="folders of simulated pushing trajectories")
    parser.add_argument("--files", type=int, default=400, help="at most this many files, spread over the folders")
    parser.add_argument("--noise", type=comma_list, default="0,1,2",
                        help="pixels of position error for the image's cues, comma-separated")
    args = parser.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    files = trajectory_files(args.data, "no trajectories (*.hdf5)")
    files = files[:: max(1, len(files) // args.files)][: args.files]
    per_file = [s for s in (steps_of(p) for p in progress_bar(files, desc="files")) if s is not None]
    if len(per_file) < 5:
        raise SystemExit("fewer than 5 files have the tool and an object tracked over three frames")
    split = int(0.8 * len(per_file))
    parts = {"train": per_file[:split], "test": per_file[split:]}
    labels = {k: np.concatenate([s["moved"] for s in v]) for k, v in parts.items()}
    calm = {k: np.concatenate([s["after_still"] for s in v]) for k, v in parts.items()}
    rng = np.random.default_rng(0)
    rows, results = [], {}
    variants = [("pixels", float(n)) for n in args.noise] + [("world", 0.0)]
    for space, noise in variants:
        positions = {k: np.concatenate([s[space] for s in v]) for k, v in parts.items()}
        noisy = {k: p + rng.normal(0, noise, p.shape) for k, p in positions.items()}
        for kind in ("geometry", "history", "both"):
            auc = fit_auc(cues(noisy["train"], kind), labels["train"], cues(noisy["test"], kind), labels["test"])
            name = f"{kind}_{space}" + (f"_noise{noise:g}px" if space == "pixels" else "")
            results[name] = auc
            rows.append([kind, space, noise if space == "pixels" else "", auc])
        # The onset: geometry alone, on steps after a still one (history is zero there by definition).
        x = {k: cues(noisy[k], "geometry")[calm[k]] for k in parts}
        auc = fit_auc(x["train"], labels["train"][calm["train"]], x["test"], labels["test"][calm["test"]])
        results[f"onset_geometry_{space}" + (f"_noise{noise:g}px" if space == "pixels" else "")] = auc
        rows.append(["geometry, onset steps only", space, noise if space == "pixels" else "", auc])
    table = markdown_table(["cues", "positions", "noise (px)", "ROC AUC"], rows)
    print(table)
    summary = {f"auc_{k.replace('.', '_')}": v for k, v in results.items()}
    notes = (f"{len(per_file)} files of {', '.join(args.data)}: the first {split} fit ({len(labels['train'])} "
             f"steps), the rest scored ({len(labels['test'])} steps, {labels['test'].mean():.0%} moving). Moved: the "
             f"object's pixel moved more than {GATE_MOVED_PX} px in the step. Geometry: the object's offset from the "
             "tool and their distance, the tool's motion in the step and its component towards the object; history: "
             "how far the object's pixel moved in the step before (in the world: its centre, in cm). All true, from "
             "the simulator, plus the noise.")
    write_results("contact_cues", summary, {"auc": results, "files": len(per_file),
                                            "steps": {k: int(len(v)) for k, v in labels.items()},
                                            "test_moving_share": float(labels["test"].mean()),
                                            "test_onsets": int(labels["test"][calm["test"]].sum()),
                                            "test_after_still": int(calm["test"].sum())}, table, notes)


if __name__ == "__main__":
    main()
