"""Where the learned pushing planner's episodes go wrong: what it believes, promises and does at each decision.

Run: python benchmarks/bench_belief.py --ckpt CKPT [--tasks 50] [--policy learned] [--steps 15]
     [--learned-step 0.015] [--push-weight 1] [--push-path-weight 3] [--camera workspace-top]

Each episode is the pushing benchmark's (``robonet bench push``: the same seeded tasks,
planner and cost, run by the same ``run_episode``), its policy wrapped to record, at every
decision, the object's true pixel, the planner's belief of it (carried by the model's own
predictions, or re-read every step with ``--policy learned-tracked``), where the chosen plan
promises the object ends, the goal's pixel and how far the tool is from the object. A failure
can then be told apart: a belief that wandered off (the planner pushes a phantom), a promise
the push does not keep, or an object left behind. Writes benchmarks/results/belief.json
(``ROBONET_RESULTS_SUFFIX`` for others): summary figures below, each decision's medians for
the failed and the successful episodes, every episode's rows, and a chart.
"""

from __future__ import annotations

import argparse
import os

import numpy as np
import torch
from common import DOCS, markdown_table, suffixed, write_results

from robonet.control.episode import run_episode
from robonet.control.policies.base import Choice, Observation, Policy
from robonet.control.policies.push import PushPolicySpec
from robonet.control.push_config import LEARNED, ControlBenchConfig, push_planner
from robonet.control.tasks.push import PushScene
from robonet.errors import RoboNetError
from robonet.progress import progress_bar
from robonet.projection import pixel_rc
from robonet.sim.names import robot_list

# Decisions over which an object that moved less than STALL_CM counts as left where it was.
STALL_DECISIONS, STALL_CM = 5, 1.0


class Tracing(Policy):
    """``policy``, with a row of what it saw, believed and promised at each decision."""

    def __init__(self, policy: Policy, scene: PushScene):
        self.policy, self.scene, self.name, self.rows = policy, scene, policy.name, []
        self.goal = scene.goal_pixel()[0]

    def act(self, obs: Observation) -> Choice:
        scene = self.scene
        true = scene.object_pixel()[0]
        tool = scene.robot.data.xpos[int(scene.robot.scene.tool_body)][:2]
        choice = self.policy.act(obs)
        self.rows.append({
            "distance_cm": scene.distance() * 100,
            "belief_error_px": float(np.linalg.norm(choice.belief[0] - true)),
            "belief_to_goal_px": float(np.linalg.norm(choice.belief[0] - self.goal)),
            "true_to_goal_px": float(np.linalg.norm(true - self.goal)),
            "promise_to_goal_px": float(np.linalg.norm(choice.track[-1, 0] - self.goal)),
            "tool_object_cm": float(np.linalg.norm(tool - scene.object_position()[:2]) * 100)})
        return choice


def radius_px(scene: PushScene) -> float:
    """The success radius around the goal in plan-size pixels (the mean over four directions)."""
    ring = scene.goal + scene.radius * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])
    return float(np.linalg.norm(pixel_rc(scene.matrix, ring) - scene.goal_pixel(), axis=-1).mean())


def trace(task, spec: PushPolicySpec, steps: int) -> dict:
    scene = PushScene(task)
    try:
        # Where the tool starts: on the goal's side of the object (cosine near 1) or behind it (near -1).
        tool = scene.robot.data.xpos[int(scene.robot.scene.tool_body)][:2] - scene.object_position()[:2]
        goal = scene.goal[:2] - scene.object_position()[:2]
        side = float(tool @ goal / max(float(np.linalg.norm(tool) * np.linalg.norm(goal)), 1e-9))
        tracing = Tracing(spec.build(scene), scene)
        result = run_episode(scene, tracing, steps)
        return {"task": task.name, "robot": task.robot, "success": result.success,
                "final_distance_cm": result.final_distance * 100, "radius_px": radius_px(scene), "start_side": side,
                "rows": tracing.rows}
    finally:
        scene.close()


def median_of(episodes: list[dict], key: str, t: int) -> float:
    values = [e["rows"][t][key] for e in episodes]
    return float(np.median(values)) if values else float("nan")


def summarize(episodes: list[dict]) -> dict[str, float]:
    failed = [e for e in episodes if not e["success"]]
    done = [e for e in episodes if e["success"]]
    last = -1

    def share(rows: list[dict], test) -> float:
        return float(np.mean([test(e) for e in rows])) if rows else float("nan")

    def stalled(e: dict) -> bool:
        # From the distance at the last STALL_DECISIONS decisions to where the episode ended.
        window = [r["distance_cm"] for r in e["rows"][-STALL_DECISIONS:]] + [e["final_distance_cm"]]
        return max(window) - min(window) < STALL_CM

    return {
        "success": share(episodes, lambda e: e["success"]),
        "belief_error_px_last": median_of(episodes, "belief_error_px", last),
        "belief_error_px_last_failed": median_of(failed, "belief_error_px", last),
        "failed_believed_within_radius": share(
            failed, lambda e: e["rows"][last]["belief_to_goal_px"] <= e["radius_px"]),
        "failed_promised_within_radius": share(
            failed, lambda e: e["rows"][last]["promise_to_goal_px"] <= e["radius_px"]),
        "failed_stalled": share(failed, stalled),
        "failed_final_distance_cm": float(np.median([e["final_distance_cm"] for e in failed])) if failed
        else float("nan"),
        "tool_object_cm_last_failed": median_of(failed, "tool_object_cm", last),
        "tool_object_cm_last_succeeded": median_of(done, "tool_object_cm", last),
        "radius_px": float(np.median([e["radius_px"] for e in episodes])),
        "success_tool_on_goal_side": share([e for e in episodes if e["start_side"] > 0.5], lambda e: e["success"]),
        "success_tool_behind": share([e for e in episodes if e["start_side"] < -0.5], lambda e: e["success"]),
    }


KEYS = ("distance_cm", "true_to_goal_px", "belief_to_goal_px", "belief_error_px", "promise_to_goal_px",
        "tool_object_cm")


def chart(name: str, by_decision: dict[str, dict[str, list[float]]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharey=True)
    for ax, (group, medians) in zip(axes, by_decision.items(), strict=True):
        t = np.arange(1, len(medians["true_to_goal_px"]) + 1)
        for key, label in (("true_to_goal_px", "object (true)"), ("belief_to_goal_px", "planner's belief"),
                           ("promise_to_goal_px", "chosen plan's promise")):
            ax.plot(t, medians[key], marker="o", ms=3, label=label)
        ax.set_title(f"{group} episodes (median)")
        ax.set_xlabel("decision")
    axes[0].set_ylabel("pixels from the goal")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    DOCS.mkdir(parents=True, exist_ok=True)
    fig.savefig(DOCS / f"{name}.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", required=True, help="an object or video model (or comma-separated ensemble)")
    parser.add_argument("--policy", choices=LEARNED, default="learned")
    parser.add_argument("--robots", type=robot_list, default="sawyer,panda,widowx")
    parser.add_argument("--tasks", type=int, default=50, help="per robot (task seed 0, the benchmark's)")
    parser.add_argument("--steps", type=int, default=15)
    parser.add_argument("--learned-step", type=float, default=0.015)
    parser.add_argument("--push-weight", type=float, default=1.0)
    parser.add_argument("--push-path-weight", type=float, default=3.0)
    parser.add_argument("--camera", default="workspace-top")
    args = parser.parse_args()
    if args.tasks < 1 or args.steps < STALL_DECISIONS:
        raise SystemExit(f"--tasks must be at least 1 and --steps at least {STALL_DECISIONS}")
    try:
        # The benchmark's own config builds the tasks and the policy: these are its episodes.
        bench = ControlBenchConfig(robots=args.robots, per_robot=args.tasks, steps=args.steps, policies=(args.policy,),
                                   ckpt=args.ckpt, push_weight=args.push_weight,
                                   push_path_weight=args.push_path_weight, camera=args.camera,
                                   learned=push_planner(step=args.learned_step))
        (spec,), tasks = bench.specs(), bench.tasks()
        torch.set_num_threads(os.cpu_count() or 1)
        episodes = [trace(task, spec, args.steps) for task in progress_bar(tasks, desc="episodes", unit="task")]
    except (RoboNetError, OSError, ValueError) as e:
        raise SystemExit(f"bench_belief.py: {e}") from None
    groups = {"failed": [e for e in episodes if not e["success"]], "successful": [e for e in episodes if e["success"]]}
    by_decision = {g: {k: [median_of(rows, k, t) for t in range(args.steps)] for k in KEYS}
                   for g, rows in groups.items()}
    summary = summarize(episodes)
    table = markdown_table(["decision", *(f"{g}: {k}" for g in groups for k in KEYS[1:])],
                           [[t + 1, *(by_decision[g][k][t] for g in groups for k in KEYS[1:])]
                            for t in range(args.steps)])
    print(table)
    print("; ".join(f"{k} {v:.3g}" for k, v in summary.items()))
    chart(suffixed("belief"), by_decision)
    notes = (f"Model: {args.ckpt}, policy {args.policy}, {len(episodes)} tasks ({args.tasks} per robot, task seed 0, "
             f"camera {args.camera}), {args.steps} decisions, {args.learned_step} m steps, push weight "
             f"{args.push_weight}, path weight {args.push_path_weight}. Pixels at 48x64 (the success radius is "
             f"{summary['radius_px']:.1f} px); medians over episodes. A failed episode is 'stalled' if its object "
             f"moved less than {STALL_CM} cm over its last {STALL_DECISIONS} decisions. The tool starts on the goal's "
             "side when the cosine between it and the goal, seen from the object, is over 0.5, behind it under -0.5.")
    write_results("belief", summary, {"by_decision": by_decision, "episodes": episodes,
                                      "config": vars(args)}, table, notes)


if __name__ == "__main__":
    main()
