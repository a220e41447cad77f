"""Why a video model copies the last frame, and what makes it learn motion: the diagnosis.

Run: python benchmarks/bench_motion.py [--steps 400] [--data DIR ...] [--skip-train]

Part 1, the data at the model's 48x64: per collection (the plain mixed lab of
``robonet collect`` and the pushing data of ``bench_train.py``), the share of pixels that
change per step, how far the tool moves in the image per step, the object's size, how often
an object is moved, and the cameras' elevation (the pushing tasks use >= 40 degrees).
Read from the files' own simulator annotations (object and tool poses, camera matrices).

Part 2, learnability in the synthetic world (``robonet.synthetic`` at 48x64, motion a known
function of the action): ``tiny`` trained for ``--steps`` steps per variant, one change at a
time from the old architecture to the recipe, then measured closed loop on 64 held-out clips
(``robonet.train.motion``): transport of a designated pixel on the end effector (gain 1 =
follows, 0 = copies; error ratio 1.0 = what copying scores), PSNR against copy-last, flow
magnitudes, the previous frame's mask share, mask entropy, and the gradient norm of the
flow heads and the mask/pixel head over training (TensorBoard scalars of the run).

Writes benchmarks/results/motion.json and docs/benchmarks/motion.md.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from common import RESULTS, markdown_table, write_results

from robonet.format.hdf5 import TrajectoryFile
from robonet.models import get_config, register_config
from robonet.models.configs import LEGACY_DEFAULTS
from robonet.projection import project
from robonet.sim.cameras import NAMED_CAMERAS
from robonet.synthetic import write_dataset
from robonet.train import TrainConfig, checkpoint, train
from robonet.train.motion import MotionProbe, measure_motion, probe_world

SIZE = (48, 64)
CHANGED = 0.05  # a pixel "changes" when a channel moves by more than this (of 1.0)

# name: (model overrides, TrainConfig overrides); each row adds one change to an earlier one.
VARIANTS = {
    "old model (half-res flow, actions in metres), L1": (LEGACY_DEFAULTS, {}),
    "+ coarse-to-fine flow": ({"action_scale": (), "static_source": False}, {}),
    "+ actions in exploration-std units": ({"static_source": False}, {}),
    "+ pyramid L1": ({"static_source": False}, {"loss": "pyramid_l1"}),
    "+ unwarped previous frame as a source (the recipe), fp32": ({}, {"loss": "pyramid_l1"}),
    "recipe, bf16": ({}, {"loss": "pyramid_l1", "precision": "bf16"}),
    "recipe, scheduled sampling (k=50)": ({}, {"loss": "pyramid_l1", "schedule_k": 50.0}),
}


def data_stats(root: str, limit: int) -> dict[str, float]:
    paths = sorted(glob.glob(os.path.join(root, "**", "*.hdf5"), recursive=True))[:limit]
    changed, tool_px, size_px, moved, elevation = [], [], [], [], []
    for path in paths:
        with TrajectoryFile(path) as f:
            frames = torch.from_numpy(f.frames(0)).permute(0, 3, 1, 2).float() / 255
            h5 = f.h5
            matrices = h5["env/camera_matrices"][:, 0]
            tool = h5["env/eef_pose"][:, :3]
            objects = h5["env/object_poses"][:, :, :3]
            boxes = h5["env/bbox_annotations"][:, 0]
            camera = str(f.metadata["camera_configuration"]).split("+")[0]
        scale = SIZE[0] / frames.shape[-2]
        small = F.interpolate(frames, size=SIZE, mode="area")
        changed.append(float(((small[1:] - small[:-1]).abs().amax(1) > CHANGED).float().mean()))
        px = project(matrices, tool) * scale
        tool_px.append(float(np.linalg.norm(np.diff(px, axis=0), axis=1).mean()))
        size_px.append(float((boxes[0, :, 1] - boxes[0, :, 0]).max(-1).mean() * scale))
        moved.append(float(np.linalg.norm(objects[-1, :, :2] - objects[0, :, :2], axis=-1).max()))
        elevation.append(NAMED_CAMERAS[camera].elevation if camera in NAMED_CAMERAS else float("nan"))
    moved_a = np.array(moved)
    return {"trajectories": len(paths), "changed_pixel_share": float(np.mean(changed)),
            "tool_px_per_step": float(np.mean(tool_px)), "object_size_px": float(np.mean(size_px)),
            "object_moved_share": float(np.mean(moved_a > 0.01)),
            "camera_elevation_deg": float(np.nanmean(elevation)),
            "cameras_at_or_above_40_deg": float(np.nanmean(np.array(elevation) >= 40))}


def grad_norms(run: Path) -> dict[str, dict[str, float]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run / "tensorboard"))
    events.Reload()
    out = {}
    for tag in ("grad/flow_heads", "grad/pixel_head"):
        if tag in events.Tags()["scalars"]:
            values = [e.value for e in events.Scalars(tag)]
            k = max(len(values) // 5, 1)
            out[tag.split("/")[1]] = {"first_fifth": float(np.mean(values[:k])),
                                      "last_fifth": float(np.mean(values[-k:]))}
    return out


def learnability(steps: int, work: Path) -> dict[str, dict]:
    data = work / "synthetic-48x64"
    if not data.exists():
        write_dataset(data, 400, seed=0, config=probe_world(*SIZE), progress=False)
    probe = MotionProbe.synthetic(64, length=10, world=probe_world(*SIZE))
    results = {}
    for i, (name, (model_changes, run_changes)) in enumerate(VARIANTS.items()):
        config = register_config(get_config("tiny").replace(name=f"tiny-variant{i}", **model_changes))
        run = work / f"variant{i}-{steps}"
        done = run / "motion.json"
        if done.exists():  # measured by an earlier, interrupted run of this script
            results[name] = json.loads(done.read_text())
            continue
        shutil.rmtree(run, ignore_errors=True)
        settings = {"precision": "fp32", **run_changes}
        cfg = TrainConfig(data=str(data), out=str(run), model=config.name, load_T=10, img_size=SIZE, batch_size=16,
                          steps=steps, cache=True, val_every=10**9, checkpoint_every=10**9, gif_every=10**9, seed=0,
                          **settings)
        began = time.time()
        model, _ = checkpoint.load_model(train(cfg))
        motion = measure_motion(model, probe, "fp32")
        motion["train_s"] = time.time() - began
        motion["grad"] = grad_norms(run)
        done.write_text(json.dumps(motion))
        results[name] = motion
        print(name, {k: [round(v, 3) for v in motion[k][:2]] for k in ("ee_gain", "ee_error_ratio")}, flush=True)
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--data", nargs="*", default=[], help="NAME=DIR collections for part 1")
    parser.add_argument("--limit", type=int, default=300, help="trajectories read per collection")
    parser.add_argument("--skip-train", action="store_true", help="part 1 only; part 2 from the last motion.json")
    parser.add_argument("--work", default=str(Path(tempfile.gettempdir()) / "robonet-bench-motion"))
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    stats = {name: data_stats(root, args.limit) for name, root in (item.split("=", 1) for item in args.data)}
    keys = ["trajectories", "changed_pixel_share", "tool_px_per_step", "object_size_px", "object_moved_share",
            "camera_elevation_deg", "cameras_at_or_above_40_deg"]
    data_table = markdown_table(["collection", *keys], [[n, *(s[k] for k in keys)] for n, s in stats.items()])
    print(data_table)
    if args.skip_train:  # part 1 only: keep the variants of the last full run
        last = json.loads((RESULTS / "motion.json").read_text())["detail"]
        runs, args.steps = last["variants"], last["steps"]
    else:
        runs = learnability(args.steps, Path(args.work))

    def at(motion: dict, key: str, step: int) -> float:
        return motion[key][step - 1]

    rows = [[name, at(m, "ee_gain", 1), at(m, "ee_gain", 5), at(m, "ee_error_ratio", 1), at(m, "ee_error_ratio", 5),
             at(m, "psnr", 1) - at(m, "copy_psnr", 1), at(m, "psnr", 5) - at(m, "copy_psnr", 5),
             float(np.mean(m["flow_px"])), float(np.mean(m["flow_px_on_ee"])), float(np.mean(m["prev_mask"])),
             float(np.mean(m["mask_entropy"])),
             m["grad"].get("flow_heads", {}).get("first_fifth", float("nan")),
             m["grad"].get("flow_heads", {}).get("last_fifth", float("nan")),
             m["grad"].get("pixel_head", {}).get("last_fifth", float("nan"))] for name, m in runs.items()]
    train_table = markdown_table(
        ["variant", "gain s1", "gain s5", "error ratio s1", "error ratio s5", "PSNR gain dB s1", "PSNR gain dB s5",
         "flow px", "flow px on EE", "prev mask", "mask entropy", "grad flow (first 1/5)", "grad flow (last 1/5)",
         "grad mask/pixel (last 1/5)"], rows)
    print(train_table)
    recipe = runs.get("+ unwarped previous frame as a source (the recipe), fp32")
    old = runs.get("old model (half-res flow, actions in metres), L1")
    summary = {}
    if recipe and old:
        summary = {"recipe_error_ratio_step1": recipe["ee_error_ratio"][0],
                   "old_error_ratio_step1": old["ee_error_ratio"][0],
                   "recipe_gain_step1": recipe["ee_gain"][0], "old_gain_step1": old["ee_gain"][0]}
    for name, s in stats.items():
        summary[f"{name}_object_moved_share"] = s["object_moved_share"]
        summary[f"{name}_changed_pixel_share"] = s["changed_pixel_share"]
    notes = (f"Part 2: `tiny`, {args.steps} steps of batch 16 on 400 synthetic trajectories, clips of 10 frames "
             "(2 context, 8 predicted), lr 1e-3 annealed to 0, seed 0 (one seed: differences under ~0.05 in gain are "
             "noise); measured closed loop on 64 held-out clips, steps s1 and s5 after the context.")
    write_results("motion", summary, {"data": stats, "variants": runs, "steps": args.steps},
                  "## The data at 48x64\n\n" + data_table + "\n\n## Learnability (synthetic world)\n\n" + train_table,
                  notes)


if __name__ == "__main__":
    main()
