"""Does the learned video model move the designated pixel the way the world moves it?

Run: python benchmarks/bench_transport.py [--ckpt CKPT] [--tasks 3]

On each pushing task the oracle planner pushes the object for a few steps; the executed
actions are then replayed open-loop through the learned model with designated pixels on
the object and on the gripper, and the model's transported positions are compared with the
true (projected) ones. A model whose pixel maps stay put while the arm and object move
gives the planner no signal, whatever its image metrics. Writes
benchmarks/results/transport.json and docs/benchmarks/transport.md.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator

import numpy as np
import torch
from bench_planning import DEFAULT_CKPT, camera_of
from common import markdown_table, write_results

from robonet.control.footprints import CommandedFootprints
from robonet.control.learned import HybridLearnedPredictor, ObjectMotionPredictor, load_predictor
from robonet.control.policies.base import Observation
from robonet.control.policies.push import PushPolicySpec
from robonet.control.push_config import push_planner
from robonet.control.tasks.push import PushScene, push_tasks
from robonet.planning import expected_pixels, point_maps
from robonet.progress import progress_bar
from robonet.projection import pixel_rc
from robonet.sim.names import robot_list
from robonet.train.metrics import psnr


def _open_loop(task, predictor, act
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Execute ``act(scene, frames, actions, states)`` (it steps the robot from the task's start,
    yielding each action as executed) in the task's scene, then replay those actions
    open-loop through the model from the same start: the start (M, 2), true (T, M, 2) and
    predicted (T, M, 2) pixels of the object and of the tool, and whether the arm hid the
    object's centre from the camera after each step (T,): a pixel then on the arm moves
    with the arm in any model of the image; and each map's mass before the model
    renormalised it (T, M): 1 where its warps and masks kept the mass; and the PSNR (dB) of
    the predicted frames against the real ones (T, 2), the model's, then the last context
    frame's (copying it), or None from a model that predicts no frames."""
    scene = PushScene(task)
    try:
        tracked = [scene.body, int(scene.robot.scene.tool_body)]

        def pixels() -> np.ndarray:
            return pixel_rc(scene.matrix, scene.robot.data.xpos[tracked])

        (first, second), (still,), states = scene.start()
        start, command = pixels(), scene.robot.commanded_pose
        actions, true, hidden, real = [], [], [], []
        for action in act(scene, [first, second], [still], list(states)):
            actions.append(action)
            true.append(pixels())
            hidden.append(not scene.object_visible())
            real.append(scene.observe())
        with torch.no_grad():
            out = predictor.predict(torch.stack([first, second])[None], torch.tensor(still[:4])[None, None].float(),
                                    torch.tensor(np.stack(actions))[None].float(),
                                    pixel_maps=point_maps(torch.from_numpy(start), scene.plan_size)[None],
                                    context_states=torch.from_numpy(np.stack(states))[None].float(),
                                    tool_points=CommandedFootprints(scene, 2).from_command(command, [still],
                                                                                           np.stack(actions)[None]))
        # An object model moves points, not maps: it has no mass to keep (NaN in the table).
        mass = (out.map_mass[0].numpy() if out.map_mass is not None
                else np.full(out.maps.shape[1:3], np.nan))
        quality = None
        if out.frames is not None:
            truth = torch.stack(real)[None]
            quality = torch.stack([psnr(out.frames[:1].float(), truth)[0],
                                   psnr(second[None, None].expand_as(truth), truth)[0]], dim=1).numpy()
        return start, np.stack(true), expected_pixels(out.maps[0]).numpy(), np.array(hidden), mass, quality
    finally:
        scene.close()


def _cos(a: np.ndarray, b: np.ndarray) -> float:
    return float(a @ b / max(float(np.linalg.norm(a) * np.linalg.norm(b)), 1e-9))


def _moves(prefix: str, start: np.ndarray, true: np.ndarray, predicted: np.ndarray,
           errors: bool = True) -> dict[str, float]:
    """Figures of the last step, and each step's errors (lists, ``*_by_step``)."""
    out = {}
    if errors:
        for i, point in enumerate(("object", "tool")):
            out[f"{prefix}{point}_error_by_step"] = np.linalg.norm(predicted[:, i] - true[:, i], axis=-1).tolist()
            out[f"{prefix}{point}_true_by_step"] = np.linalg.norm(true[:, i] - start[i], axis=-1).tolist()
    true, predicted = true[-1], predicted[-1]
    for i, point in enumerate(("object", "tool")):
        out[f"{prefix}{point}_true_px"] = float(np.linalg.norm(true[i] - start[i]))
        out[f"{prefix}{point}_model_px"] = float(np.linalg.norm(predicted[i] - start[i]))
        if errors:
            out[f"{prefix}{point}_error_px"] = float(np.linalg.norm(predicted[i] - true[i]))
    if errors:
        # Where the model sends the object's pixel: along the object's true motion, or along
        # the tool's (a pixel dragged by the arm's flow)?
        model_object = predicted[0] - start[0]
        out[f"{prefix}object_cos_true_object"] = _cos(model_object, true[0] - start[0])
        out[f"{prefix}object_cos_true_tool"] = _cos(model_object, true[1] - start[1])
    return out


def replay(task, predictor, steps: int) -> dict[str, float]:
    """The oracle planner pushes for ``steps`` actions."""
    def push(scene, frames, actions, states) -> Iterator[np.ndarray]:
        oracle = PushPolicySpec("oracle", push_planner()).build(scene)
        obs = Observation(frames, actions, 0, scene, scene.rng, states)  # the oracle plans in the physics
        for t in range(1, steps + 1):
            obs.t = t
            yield scene.step(oracle.act(obs).action, t)[:4]

    start, true, predicted, hidden, mass, quality = _open_loop(task, predictor, push)
    frames = {} if quality is None else {"frame_psnr_gain_db": float(quality[-1, 0] - quality[-1, 1]),
                                         "frame_psnr_db_by_step": quality[:, 0].tolist(),
                                         "copy_psnr_db_by_step": quality[:, 1].tolist()}
    return {"task": task.name, **_moves("", start, true, predicted), "object_hidden_steps": int(hidden.sum()),
            **frames, "object_hidden_by_step": hidden.astype(float).tolist(),
            "object_map_mass_by_step": mass[:, 0].tolist(), "tool_map_mass_by_step": mass[:, 1].tolist()}


def planned(task, predictor, steps: int, ckpt: str) -> dict[str, float]:
    """The learned planner pushes for ``steps`` actions, told the object's true pixel every
    step (``learned-tracked``). Oracle pushes are gentle and well aimed; a planner picks, out
    of many sampled sequences, those the model says end nearest the goal, which are where
    the model is most wrong in that direction. So the same figures on the planner's own
    actions, and how near the goal the model promised the object against where it ended."""
    heights = []  # after each step, cm: the end effector over its start, and the object below its start
    goals = []  # the goal's pixel, read from the one scene the replay opens

    def plan(scene, frames, actions, states) -> Iterator[np.ndarray]:
        goals.append(scene.goal_pixel()[0])
        policy = PushPolicySpec("learned-tracked", push_planner(), ckpt).build(scene)
        obs = Observation(frames, actions, 0, scene, scene.rng, states)
        start = (float(scene.robot.tool_pose()[2]), float(scene.object_position()[2]))
        for t in range(1, steps + 1):
            obs.t = t
            action = scene.step(policy.act(obs).action, t)
            obs.record(action, scene.observe(), scene.robot.state())
            # The tool's pose, not the RoboNet state: the state's z is normalised to the bounds.
            heights.append((100 * (float(scene.robot.tool_pose()[2]) - start[0]),
                            100 * (start[1] - float(scene.object_position()[2]))))
            yield action[:4]

    start, true, predicted, hidden, _, _ = _open_loop(task, predictor, plan)
    goal = goals[0]
    return {"task": task.name, **_moves("planned_", start, true, predicted),
            "planned_goal_px_start": float(np.linalg.norm(start[0] - goal)),
            "planned_goal_px_promised": float(np.linalg.norm(predicted[-1, 0] - goal)),
            "planned_goal_px_reached": float(np.linalg.norm(true[-1, 0] - goal)),
            "planned_object_hidden_steps": int(hidden.sum()),
            # Pushing data keeps the tool within a few cm of the object's height; an object
            # that fell off the table drops tens of cm.
            "planned_eef_rise_max_cm": max(h[0] for h in heights),
            "planned_object_drop_cm": max(h[1] for h in heights)}


def retreat(task, predictor, steps: int, speed: float = 0.03) -> dict[str, float]:
    """The tool moves straight away from the object, which stays: any motion the model gives
    the object's pixel is drag (a model whose flows follow the tool without contact predicts
    pulls that do not happen, which a planner then exploits)."""
    def away(scene, frames, actions, states) -> Iterator[np.ndarray]:  # blind: it reads none of them
        direction = scene.robot.data.xpos[int(scene.robot.scene.tool_body)][:2] - scene.object_position()[:2]
        direction = speed * direction / max(float(np.linalg.norm(direction)), 1e-6)
        for t in range(1, steps + 1):
            yield scene.step(np.array([*direction, 0.0, 0.0]), t)[:4]

    return {"task": task.name, **_moves("retreat_", *_open_loop(task, predictor, away)[:3], errors=False)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", default=str(DEFAULT_CKPT))
    parser.add_argument("--robots", type=robot_list, default="sawyer,panda,widowx")
    parser.add_argument("--tasks", type=int, default=5, help="per robot")
    parser.add_argument("--steps", type=int, default=8)
    parser.add_argument("--no-planned", dest="planned", action="store_false",
                        help="skip the probe on the learned planner's own actions (the slow one)")
    parser.add_argument("--camera", default=None, help="one named camera for every task; default: the camera on "
                        "the model's card (a shipped model's), else each task's own")
    args = parser.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    predictor = load_predictor(args.ckpt)
    if isinstance(predictor, HybridLearnedPredictor):
        predictor.objects = 1  # the designated pixels are the object's, then the tool's
    # An object model moves every designated pixel as an object: its tool figures would say nothing.
    objects_only = all(isinstance(m, ObjectMotionPredictor) for m in getattr(predictor, "members", [predictor]))
    args.camera = camera_of(args.ckpt, args.camera)
    tasks = push_tasks(args.robots, args.tasks, cameras=(args.camera,))
    rows = [replay(task, predictor, args.steps) for task in progress_bar(tasks, desc="oracle pushes", unit="task")]
    retreats = [retreat(task, predictor, args.steps // 2) for task in progress_bar(tasks, desc="retreats", unit="task")]
    plans = [planned(task, predictor, args.steps, args.ckpt)
             for task in progress_bar(tasks, desc="planned pushes", unit="task")] if args.planned else []
    keys = [k for k in rows[0] if k != "task" and not k.endswith("_by_step")]
    back_keys = [k for k in retreats[0] if k != "task"]
    mean = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    mean |= {k: float(np.mean([r[k] for r in retreats])) for k in back_keys}
    plan_keys = [k for k in plans[0] if k != "task" and not k.endswith("_by_step")] if plans else []
    mean |= {k: float(np.mean([r[k] for r in plans])) for k in plan_keys}
    # 1.0 is what a model that moves nothing scores; 0 is perfect transport.
    in_view = [r for r in rows if r["object_hidden_steps"] == 0]  # the arm never in front of the object
    summary = {"object_error_ratio": mean["object_error_px"] / mean["object_true_px"],
               **({} if objects_only else {"tool_error_ratio": mean["tool_error_px"] / mean["tool_true_px"]}),
               "object_error_ratio_in_view": (float(np.mean([r["object_error_px"] for r in in_view])
                                              / np.mean([r["object_true_px"] for r in in_view])) if in_view
                                              else float("nan")),
               "tasks_in_view": len(in_view),
               **({"planned_object_error_ratio": mean["planned_object_error_px"] / mean["planned_object_true_px"]}
                  if plans else {}),
               **({"planned_tool_error_ratio": mean["planned_tool_error_px"] / mean["planned_tool_true_px"]}
                  if plans and not objects_only else {}),
               # Backward warping neither keeps nor copies a map's mass by construction; how far
               # from 1 it strays before renormalising says how much the expected pixel is the
               # transport's and how much the division's.
               **{f"{point}_map_mass_{stat}": float(fn([r[f"{point}_map_mass_by_step"] for r in rows]))
                  for point in ("object", "tool")
                  for stat, fn in (("min", np.min), ("max", np.max),
                                   ("mean_abs_change", lambda m: np.mean(np.abs(np.array(m) - 1))))},
               **{f"median_{k}": float(np.median([r[k] for r in rows])) for k in keys if "_cos_" in k},
               **{f"mean_{k}": v for k, v in mean.items()}}
    table = markdown_table(["task", *keys], [[r["task"], *(r[k] for k in keys)] for r in rows]
                           + [["mean", *(summary[f"mean_{k}"] for k in keys)]])
    table += "\n\nThe tool retreating from the object (it should stay):\n\n" + markdown_table(
        ["task", *back_keys], [[r["task"], *(r[k] for k in back_keys)] for r in retreats]
        + [["mean", *(summary[f"mean_{k}"] for k in back_keys)]])
    if plans:
        table += ("\n\nThe learned planner pushing, told the object's true pixel every step (its own actions "
                  "replayed open-loop):\n\n" + markdown_table(
                      ["task", *plan_keys], [[r["task"], *(r[k] for k in plan_keys)] for r in plans]
                      + [["mean", *(summary[f"mean_{k}"] for k in plan_keys)]]))
    print(table)
    filmed = f"camera {args.camera}" if args.camera else "each task its own camera"
    notes = (f"Model: {args.ckpt}; {filmed}. Pixels at the model's 48x64 frames, after {args.steps} oracle-planned "
             "pushing "
             "actions replayed open-loop; *_true_px is how far the point really moved, *_model_px how far the "
             "model's transported map moved it, *_error_px the distance between the two; the error ratios are "
             "mean error over mean true displacement (1.0 for a model that moves nothing); object_cos_* is the cosine "
             "between the model's displacement of the object's pixel and the true displacement of the object, or of "
             "the tool (near 1 with the tool: the pixel is dragged by the arm's flow)."
             + (" An object model moves every designated pixel as an object, so no tool ratio is given."
                if objects_only else "")
             + (" A hybrid's object models move the object's pixel; the tool's moves by its video model's warps."
                if isinstance(predictor, HybridLearnedPredictor) else ""))
    # How the error grows along the replay: is the first step already wrong, or do errors compound?
    by_step = {k: np.mean([r[k] for r in rows], axis=0).tolist() for k in rows[0] if k.endswith("_by_step")}
    print("mean per step: " + "; ".join(f"{k} " + " ".join(f"{v:.2f}" for v in vals) for k, vals in by_step.items()))
    write_results("transport", summary, {"tasks": rows, "retreats": retreats, "planned": plans,
                                         "mean_by_step": by_step}, table, notes)


if __name__ == "__main__":
    main()
