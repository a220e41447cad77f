"""Do an ensemble's models disagree where the planner's pushes fool them?

Run: python benchmarks/bench_disagreement.py --ckpt A.pt[,B.pt,...] --episodes DIR[,DIR...]

A pessimistic planner (``--disagreement``, docs/models.md round 12) charges for the spread of
its models' costs, so it can only avoid a phantom push (a push the model imagines) where the
models disagree about it. This replays recorded episodes of a learned planner (the folders
``bench_train.py --planner-data`` writes, ``planner-data-*``) open-loop through each model
from the episode's first two frames, with a designated pixel on the object, and compares the
models' object pixels after ``--steps`` planner actions with the truth and with each other.
A phantom push here is an episode whose object stayed within 0.5 px while the models' mean
moved it more than 2 px. With one checkpoint it screens that model alone: how far it moves
still objects on a planner's pushes (the spread is then zero). It also records how near the
tool came to the object on the table, and films the largest phantom push (what happened
above what was predicted). With ``--state-dz`` a model that reads the robot's state is told
the arm was that much higher (normalised z) than it was: whether its predicted pushes change
says whether it reads the height. Writes benchmarks/results/disagreement.json,
docs/benchmarks/disagreement.md and, when there is a phantom push, disagreement.png.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import torch
from common import DOCS, markdown_table, suffixed, trajectory_files, write_results

import robonet.format.hdf5 as hdf5
from robonet.control.learned import EnsemblePredictor, checkpoint_list, load_predictor
from robonet.data.tracks import pixel_tracks, tool_footprints
from robonet.flags import comma_list
from robonet.media import draw_points, save_png
from robonet.planning import expected_pixels, point_maps
from robonet.progress import progress_bar

STILL_PX, PHANTOM_PX, MOVED_PX = 0.5, 2.0, 2.0
OBJECT, TOOL, BELIEF = (40, 120, 255), (40, 220, 40), (255, 40, 40)


def is_phantom(row: dict) -> bool:
    """A still object that the models' mean moved."""
    return row["true_px"] < STILL_PX and row["mean_moved_px"] > PHANTOM_PX


def replay(path: Path, ensemble: EnsemblePredictor, names: list[str], steps: int,
           state_dz: float = 0.0) -> tuple[dict, dict] | None:
    """One episode's figures and what :func:`phantom_sheet` films of it, or None where the
    object's pixel is not tracked at the start or the end (hidden behind the arm, or out of view)."""
    size = ensemble.image_size
    with hdf5.open(path) as f:
        tracks, length, footprints = pixel_tracks(f, size), f.T, tool_footprints(f, size)
        if tracks is None or length < steps + 2:
            return None
        (points, valid), t0 = tracks, 1  # step 0 is the task's still step; the planner acts from 1
        if not (valid[t0, 0, 1] and valid[t0 + steps, 0, 1]):
            return None
        frames = torch.from_numpy(f.frames(0, 0, t0 + steps + 1, size=size)).permute(0, 3, 1, 2).float() / 255
        actions = torch.from_numpy(f.actions[:, :4]).float()
        states = torch.from_numpy(np.asarray(f.states[:t0 + 1], dtype=np.float32))
        states[:, 2] += state_dz
        # How near the tool came to the object on the table: a pass that never comes within
        # reach cannot have pushed it, whatever the image shows.
        tool, objects = f.env_array("eef_pose"), f.env_array("object_poses")
        nearest_cm = 100 * float(np.linalg.norm(tool[t0:t0 + steps + 1, :2] - objects[t0:t0 + steps + 1, 0, :2],
                                                axis=1).min())
    start, true = points[t0, 0, 1], points[t0 + steps, 0, 1]
    maps = point_maps(torch.from_numpy(start[None]), size)[None]
    with torch.no_grad():
        out = ensemble.predict(frames[None, :t0 + 1], actions[None, :t0], actions[None, t0:t0 + steps],
                               pixel_maps=maps, context_states=states[None],
                               tool_points=None if footprints is None
                               else torch.from_numpy(footprints[None, :t0 + steps + 1, 0]))
    each = expected_pixels(out.member_maps[:, 0, -1, 0]).numpy()  # (K, 2): each model's object pixel at the end
    mean = each.mean(0)
    after, shown = points[t0 + 1:t0 + steps + 1, 0], valid[t0 + 1:t0 + steps + 1, 0]
    sheet = {"true": frames[t0 + 1:], "object": (after[:, 1], shown[:, 1]), "tool": (after[:, 0], shown[:, 0]),
             "start": (np.broadcast_to(start, (steps, 2)), None),
             "predicted": out.frames[0].float(),  # the first model's frames, the models' mean pixel
             "model": (expected_pixels(out.maps[0, :, 0]).numpy(), None)}
    row = {"file": path.name, "folder": path.parent.name, "true_px": float(np.linalg.norm(true - start)),
            "mean_moved_px": float(np.linalg.norm(mean - start)), "mean_error_px": float(np.linalg.norm(mean - true)),
            "spread_px": float(np.linalg.norm(each - mean, axis=1).mean()), "nearest_tool_cm": nearest_cm,
            **{f"{name}_error_px": float(np.linalg.norm(p - true)) for name, p in zip(names, each, strict=True)}}
    return row, sheet


def phantom_sheet(sheet: dict, scale: int = 4) -> np.ndarray:
    """One episode as two rows of frames, enlarged: what happened (the object's true pixel
    blue, the tool's green) above what the model predicted (its object pixel red, where the
    object started blue). Each mark is (T, 2) points and where each is shown (None: always)."""

    def strip(frames: torch.Tensor, marks: list[tuple[str, tuple[int, int, int]]]) -> np.ndarray:
        out = []
        for t, frame in enumerate((frames.clamp(0, 1).permute(0, 2, 3, 1).numpy() * 255).astype(np.uint8)):
            big = frame.repeat(scale, axis=0).repeat(scale, axis=1)
            for key, colour in marks:
                points, shown = sheet[key]
                if shown is None or shown[t]:
                    big = draw_points(big, (points[t] + 0.5) * scale, colour, radius=2)
            out.append(big)
        return np.concatenate(out, axis=1)

    return np.concatenate([strip(sheet["true"], [("object", OBJECT), ("tool", TOOL)]),
                           strip(sheet["predicted"], [("start", OBJECT), ("model", BELIEF)])], axis=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", required=True, help="the ensemble's checkpoints, comma-separated (or one model)")
    parser.add_argument("--episodes", type=comma_list, required=True,
                        help="folders of recorded planner episodes (bench_train.py --planner-data), comma-separated")
    parser.add_argument("--steps", type=int, default=8, help="planner actions replayed")
    parser.add_argument("--state-dz", type=float, default=0.0,
                        help="report the arm this much higher (normalised z) to a model that reads states")
    args = parser.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    ckpts = checkpoint_list(args.ckpt)
    if not ckpts:
        raise SystemExit("--ckpt: name at least one checkpoint")
    files = trajectory_files(args.episodes, "no recorded episodes (*.hdf5); bench_train.py --planner-data writes them")
    for ckpt in ckpts:
        if not Path(ckpt).is_file():
            raise SystemExit(f"{ckpt}: no such checkpoint")
    ensemble = EnsemblePredictor([load_predictor(c) for c in ckpts])
    blind = [c for c, m in zip(ckpts, ensemble.members, strict=True) if not m.model.config.use_state]
    if args.state_dz and blind:
        raise SystemExit(f"--state-dz: {', '.join(blind)} reads no states")
    stems = [Path(c).stem for c in ckpts]
    names = stems if len(set(stems)) == len(stems) else ckpts  # two runs' last.pt must not share a column
    rows, sheets = [], {}
    for path in progress_bar(files, desc="episodes"):
        replayed = replay(path, ensemble, names, args.steps, args.state_dz)
        if replayed is not None:
            row, sheet = replayed
            rows.append(row)
            if is_phantom(row):  # only a phantom may be filmed: the rest need not keep their frames
                sheets[id(row)] = sheet
    if not rows:
        raise SystemExit("no episode has the object's pixel tracked at its start and end")
    groups = {"all": rows,
              "object still": [r for r in rows if r["true_px"] < STILL_PX],
              "phantom pushes": [r for r in rows if is_phantom(r)],
              "object moved": [r for r in rows if r["true_px"] >= MOVED_PX]}
    keys = ["true_px", "mean_moved_px", "mean_error_px", "spread_px", "nearest_tool_cm",
            *(f"{n}_error_px" for n in names)]
    stats = {g: {"episodes": len(rs), **{k: float(np.mean([r[k] for r in rs])) if rs else float("nan")
                                          for k in keys}} for g, rs in groups.items()}
    phantom = stats["phantom pushes"]
    summary = {"episodes": len(rows), "phantom_pushes": phantom["episodes"],
               "phantom_spread_px": phantom["spread_px"], "phantom_error_px": phantom["mean_error_px"],
               "phantom_spread_over_error": phantom["spread_px"] / phantom["mean_error_px"]
               if phantom["episodes"] else float("nan"),
               "phantom_nearest_tool_cm": phantom["nearest_tool_cm"],
               "moved_nearest_tool_cm": stats["object moved"]["nearest_tool_cm"],
               "spread_error_correlation": float(np.corrcoef([r["spread_px"] for r in rows],
                                                             [r["mean_error_px"] for r in rows])[0, 1])
               if len(ckpts) > 1 else float("nan")}
    table = markdown_table(["episodes", "n", *keys], [[g, s["episodes"], *(s[k] for k in keys)]
                                                      for g, s in stats.items()])
    print(table)
    notes = (f"Models: {', '.join(ckpts)}. Episodes: {', '.join(args.episodes)} ({len(files)} files, {len(rows)} "
             f"with the object tracked at the start and after {args.steps} planner actions). Pixels at "
             f"{ensemble.image_size[0]}x{ensemble.image_size[1]}. true_px: how far the object's pixel moved; "
             "mean_moved_px: how far the models' mean "
             "prediction moved it; mean_error_px: that prediction's distance from the truth; spread_px: the models' "
             "mean distance from their mean; nearest_tool_cm: the tool's (end effector's) nearest approach to the "
             f"object's centre on the table over those actions. Object still: true_px < {STILL_PX}; phantom "
             f"pushes: of those, the mean moved it more than {PHANTOM_PX} px. A model's error on episodes it was "
             "trained on is in-sample." + (f" The models were told the arm was {args.state_dz:g} higher (normalised "
                                           "z) than recorded." if args.state_dz else ""))
    figure = DOCS / f"{suffixed('disagreement')}.png"
    phantoms = groups["phantom pushes"]
    if phantoms:
        worst = max(phantoms, key=lambda r: r["mean_moved_px"])
        save_png(phantom_sheet(sheets[id(worst)]), figure)
        notes += (f" The figure: the largest phantom push ({worst['folder']}/{worst['file']}, the tool's nearest "
                  f"approach {worst['nearest_tool_cm']:.1f} cm), what happened above (object blue, tool green) "
                  f"and what was predicted below ({names[0]}'s frames, the models' mean object pixel red, the start "
                  "blue).")
    else:
        figure.unlink(missing_ok=True)  # the page must not show an earlier run's phantom
    write_results("disagreement", summary, {"groups": stats, "episodes": rows, "state_dz": args.state_dz}, table,
                  notes)


if __name__ == "__main__":
    main()
