"""Does the learned model rank the planner's candidate pushes as the world would?

Run: python benchmarks/bench_ranking.py --ckpt CKPT [--tasks 5] [--camera workspace-top]

A planner succeeds with any model that orders its sampled action sequences as the physics
would, however wrong the model's pixels are in absolute terms. On each pushing task this
runs the oracle planner's first decision (CEM in the simulator, the benchmark's budget) and
keeps every sequence it sampled, with where each really leaves the object. The learned
planner's own cost then scores the same sequences from the same first frames. Per task:
the rank correlation of the two costs (Spearman), how much closer to the goal the sequence
the model ranks first really brings the object, against the oracle's pick and a random
sample's, and the model's error on the object's motion over all samples, and on the samples
that leave it still (phantom pushes). One decision per task, a fraction of a planning row's
time: a screen for models before the pushing benchmark, not a substitute for it. Writes
benchmarks/results/ranking.json and docs/benchmarks/ranking.md.
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import torch
from bench_planning import camera_of
from common import markdown_table, write_results

from robonet.control.candidates import first_decision
from robonet.control.learned import load_predictor
from robonet.control.policies.push import PushPolicySpec
from robonet.control.push_config import push_planner
from robonet.control.tasks.push import PushScene, push_tasks
from robonet.data.object_samples import STILL_PX  # the object moved less than this: a push that did not happen
from robonet.errors import RoboNetError
from robonet.planning import expected_pixels, pixel_distance_cost
from robonet.progress import progress_bar
from robonet.sim.names import robot_list

NOISE_PX = (1.0, 2.0, 4.0)  # how precise must a model be: the oracle's pick under this much noise (std, per axis)
NOISE_DRAWS = 5
RANKING_STREAM = 90  # the noise draws' own random stream of each task (PushTask.rng)
PUSHED_PX = 2.0  # moved more than this: a push whose direction is worth comparing


def _ranks(x: np.ndarray) -> np.ndarray:
    return np.argsort(np.argsort(x, kind="stable"), kind="stable").astype(float)


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Rank correlation; 0 where either side is constant (a model that moves nothing ranks nothing)."""
    ra, rb = _ranks(a) - (len(a) - 1) / 2, _ranks(b) - (len(b) - 1) / 2
    norm = float(np.sqrt((ra @ ra) * (rb @ rb)))
    return float(ra @ rb / norm) if norm > 0 and np.ptp(a) > 0 and np.ptp(b) > 0 else 0.0


def rank_task(task, ckpt: str, samples: int) -> dict[str, float]:
    scene = PushScene(task)
    try:
        obs, candidates = first_decision(scene, push_planner(samples=samples))
        true_cost, true = candidates.costs, candidates.pixels[:, :, 0]  # (N, T, 2): the object
        learned = PushPolicySpec("learned", push_planner(samples=samples), ckpt).build(scene)
        context = learned.context(obs)
        batches = np.split(candidates.sequences, np.cumsum(candidates.batches)[:-1])  # as the planner scores them
        predictions = [learned.mpc.rollout(batch, *context) for batch in batches]
        model_cost = np.concatenate([learned.mpc.cost_of(p) for p in predictions])
        predicted = np.concatenate([expected_pixels(p.maps[:, :, 0]).numpy() for p in predictions])
        goal, start = scene.goal_pixel()[0], scene.object_pixel()[0]
        maps = context[2]  # what the cost of a sequence that leaves the object still is, to the model
        still_cost = float(pixel_distance_cost(maps[None, None].expand(1, true.shape[1], *maps.shape),
                                               learned.mpc.goals, learned.mpc.last_weight)[0])
    finally:
        scene.close()
    def closer(end: np.ndarray) -> np.ndarray:  # how much closer to the goal than the start, px
        return np.linalg.norm(start - goal) - np.linalg.norm(end - goal, axis=-1)

    gain = closer(true[:, -1])  # what each sample really does

    def first(cost: np.ndarray) -> float:  # the real gain of the sample a cost ranks first
        return float(gain[int(np.argmin(cost))])

    def first_by_end(end: np.ndarray) -> float:  # ranked by where it leaves the object alone
        return first(-closer(end))

    moved = np.linalg.norm(true[:, -1] - start, axis=-1)
    error = np.linalg.norm(predicted[:, -1] - true[:, -1], axis=-1)
    still, pushes = moved < STILL_PX, moved > PUSHED_PX
    model_moved = np.linalg.norm(predicted[:, -1] - start, axis=-1)
    pick = int(np.argmin(model_cost))
    predicted_dir = (predicted[:, -1] - start) / np.maximum(model_moved, 1e-9)[:, None]
    true_dir = (true[:, -1] - start) / np.maximum(moved, 1e-9)[:, None]
    # The failure taken apart: the first choice with part of the model's prediction replaced by the truth.
    decomposed = {"contact_known_pick_gain_px": first(np.where(still, still_cost, model_cost)),
                  "final_step_pick_gain_px": first_by_end(predicted[:, -1]),
                  "true_direction_pick_gain_px": first_by_end(start + true_dir * model_moved[:, None]),
                  "true_distance_pick_gain_px": first_by_end(start + predicted_dir * moved[:, None])}
    # What precision the argmin needs: the true end points moved by noise of a fixed size, or of
    # the model's own error on each sample in a random direction.
    n = len(gain)

    def error_sizes(g: np.random.Generator) -> np.ndarray:
        angle = g.uniform(0.0, 2 * np.pi, n)
        return np.stack([np.cos(angle), np.sin(angle)], -1) * error[:, None]

    offsets = {**{f"oracle_noise{s:g}px": lambda g, s=s: g.normal(0.0, s, (n, 2)) for s in NOISE_PX},
               "model_error_sizes": error_sizes}
    rng = task.rng(RANKING_STREAM)
    for name, offset in offsets.items():
        decomposed[f"{name}_pick_gain_px"] = float(np.mean([first_by_end(true[:, -1] + offset(rng))
                                                            for _ in range(NOISE_DRAWS)]))
    return {"task": task.name, "samples": len(true_cost), "spearman": spearman(model_cost, true_cost),
            "model_pick_gain_px": first(model_cost), "oracle_pick_gain_px": first(true_cost),
            "random_gain_px": float(gain.mean()), "model_pick_promised_px": float(closer(predicted[pick, -1])),
            "pushing_samples": int((~still).sum()), "object_true_px": float(moved.mean()),
            "object_error_px": float(error.mean()),
            "phantom_px": float(model_moved[still].mean()) if still.any() else float("nan"),
            "pushed_model_px": float(model_moved[~still].mean()) if (~still).any() else float("nan"),
            "pushed_true_px": float(moved[~still].mean()) if (~still).any() else float("nan"),
            "push_direction_cos": float(np.median((predicted_dir * true_dir)[pushes].sum(-1)))
            if pushes.any() else float("nan"),
            "model_pick_still": float(still[pick]), **decomposed}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", required=True)
    parser.add_argument("--robots", type=robot_list, default="sawyer,panda,widowx")
    parser.add_argument("--tasks", type=int, default=5, help="per robot")
    parser.add_argument("--samples", type=int, default=60, help="per CEM iteration (the benchmark's 60)")
    parser.add_argument("--camera", default=None, help="one named camera for every task; default: the camera on "
                        "the model's card, else each task's own")
    args = parser.parse_args()
    if args.tasks < 1 or args.samples < 2:
        parser.error("--tasks must be >= 1 and --samples >= 2")
    try:  # a wrong checkpoint fails here, not after the first task's simulated decision
        load_predictor(args.ckpt)
    except RoboNetError as e:
        raise SystemExit(str(e)) from None
    torch.set_num_threads(os.cpu_count() or 1)
    tasks = push_tasks(args.robots, args.tasks, cameras=(camera_of(args.ckpt, args.camera),))
    rows = [rank_task(task, args.ckpt, args.samples) for task in progress_bar(tasks, desc="first decisions",
                                                                              unit="task")]
    keys = [k for k in rows[0] if k != "task"]
    mean = {k: float(np.nanmean([r[k] for r in rows])) for k in keys}
    oracle_gain = mean["oracle_pick_gain_px"]
    summary = {"median_spearman": float(np.median([r["spearman"] for r in rows])),
               "model_pick_gain_px": mean["model_pick_gain_px"], "oracle_pick_gain_px": oracle_gain,
               "random_gain_px": mean["random_gain_px"],
               "pick_gain_over_oracle": mean["model_pick_gain_px"] / oracle_gain if oracle_gain > 0 else float("nan"),
               "tasks_model_pick_closer_1px": sum(r["model_pick_gain_px"] > 1 for r in rows),
               "tasks_oracle_pick_closer_1px": sum(r["oracle_pick_gain_px"] > 1 for r in rows),
               "sample_object_error_ratio": mean["object_error_px"] / mean["object_true_px"],
               "phantom_px": mean["phantom_px"], "pushed_model_px": mean["pushed_model_px"],
               "pushed_true_px": mean["pushed_true_px"],
               "push_direction_cos": float(np.nanmedian([r["push_direction_cos"] for r in rows])),
               "tasks_model_pick_still": int(sum(r["model_pick_still"] for r in rows)),
               **{k: mean[k] for k in ("contact_known_pick_gain_px", "final_step_pick_gain_px",
                                       "true_direction_pick_gain_px", "true_distance_pick_gain_px",
                                       *(f"oracle_noise{s:g}px_pick_gain_px" for s in NOISE_PX),
                                       "model_error_sizes_pick_gain_px")},
               "tasks": len(rows)}
    table = markdown_table(["task", *keys], [[r["task"], *(r[k] for k in keys)] for r in rows]
                           + [["mean", *(mean[k] for k in keys)]])
    print(table)
    notes = (f"Model: {args.ckpt}. Each task's first decision: the oracle planner's CEM ({args.samples} samples x "
             "3 iterations, 8 steps) in the simulator; its sampled sequences scored again by the learned planner's "
             "cost from the same first frames. Pixels at the 48x64 planning frames. *_gain_px: how much closer to "
             "the goal the sequence really leaves the object (model_pick: the model's cheapest; oracle_pick: the "
             "simulator's; random: the mean sample). phantom_px: how far the model moves the object on samples "
             f"that leave it within {STILL_PX} px; pushed_*: on the others. push_direction_cos: the median cosine of "
             f"the predicted and the true displacement on samples that move the object more than {PUSHED_PX} px; "
             "model_pick_still: whether the model's first choice left the object still. The failure taken apart, "
             "the first choice's real gain when part of the prediction is replaced by the truth: "
             "contact_known (the samples that leave the object still cost what the model charges an unmoved "
             "object: a perfect contact detector), final_step (the model's own prediction, ranked by the final "
             "step's distance to the goal alone, the reference for the next two), true_direction (the model's "
             "distance of travel along the true direction) and true_distance (the model's direction, the true "
             "distance). oracle_noise*: the true end points moved by Gaussian noise of that standard deviation "
             "per axis before ranking (how precise a model must be); model_error_sizes: moved by the model's own "
             f"error on each sample, in a random direction (mean of {NOISE_DRAWS} draws each).")
    write_results("ranking", summary, {"tasks": rows}, table, notes)


if __name__ == "__main__":
    main()
