"""How well the simulated arms follow their commands, and how often a simulation fails.

For every robot and gripper: episodes of 30 autograsp-exploration steps (the default
collection policy, objects on the table), measuring after each 0.1 s step the distance
between the commanded and the measured tool position.

    python benchmarks/bench_sim_tracking.py --episodes 20
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import markdown_table, write_results  # noqa: E402

from robonet.collect import Observation, default_policy  # noqa: E402
from robonet.sim import ROBOTS, SimConfig, SimRobot  # noqa: E402

STEPS = 30


def run(robot: str, gripper: str, episodes: int) -> tuple[np.ndarray, int]:
    """Tracking errors (metres) of every step, and the number of unhealthy episodes."""
    sim = SimRobot(SimConfig(robot=robot, gripper=gripper))
    errors, failed = [], 0
    for episode in range(episodes):
        rng = np.random.default_rng(episode)
        sim.reset(rng)
        policy = default_policy()
        policy.reset(rng)
        for t in range(STEPS):
            obs = Observation(sim.state(), sim.finger_sensor(), sim.gripper_command, t)
            sim.step(policy.act(obs))
            errors.append(np.linalg.norm(sim.commanded_pose[:3] - sim.tool_pose()[:3]))
            if not sim.healthy():
                failed += 1
                break
    return np.asarray(errors), failed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    rows, detail, every, failed = [], {}, [], 0
    for robot, spec in ROBOTS.items():
        for gripper in spec.grippers:
            errors, bad = run(robot, gripper, args.episodes)
            mm = errors * 1000
            detail[f"{robot}/{gripper}"] = {"mean_mm": mm.mean(), "p99_mm": np.percentile(mm, 99),
                                            "max_mm": mm.max(), "unstable_episodes": bad,
                                            "steps": len(mm)}
            rows.append([robot, gripper, mm.mean(), np.percentile(mm, 99), mm.max(), bad])
            every.append(mm)
            failed += bad
            print(f"{robot:7s} {gripper:11s} mean {mm.mean():.3f} mm  p99 "
                  f"{np.percentile(mm, 99):.2f} mm  max {mm.max():.2f} mm  unstable {bad}",
                  flush=True)
    everything = np.concatenate(every)
    table = markdown_table(["robot", "gripper", "mean mm", "p99 mm", "max mm", "unstable episodes"],
                           rows)
    print(table)
    summary = {"mean_tracking_mm": float(everything.mean()),
               "p99_tracking_mm": float(np.percentile(everything, 99)),
               "max_tracking_mm": float(everything.max()),
               "unstable_episodes": failed,
               "episodes": args.episodes * len(rows)}
    notes = (f"{args.episodes} episodes of {STEPS} steps per robot and gripper; error measured "
             "at the end of each 0.1 s step, contacts with objects and the table included.")
    print(f"wrote {write_results('sim_tracking', summary, detail, table, notes)}")


if __name__ == "__main__":
    main()
