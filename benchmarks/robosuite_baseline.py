"""robosuite 1.5.2 stepping one robot with one 64x64 camera: the peer for bench_sim.py.

Runs in its own environment (robosuite needs mujoco==3.3.7), e.g.
    python3 -m venv /tmp/rs-venv && /tmp/rs-venv/bin/pip install mujoco==3.3.7 robosuite==1.5.2
    MUJOCO_GL=egl /tmp/rs-venv/bin/python benchmarks/robosuite_baseline.py --robot Panda
Prints one JSON object: steps per second over 30-step episodes (resets excluded), over
all episodes and in the fastest one (the figure least disturbed by other work).
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import robosuite


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--robot", default="Panda")
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--steps", type=int, default=30)
    args = parser.parse_args()
    env = robosuite.make(
        "Lift", robots=args.robot, has_renderer=False, has_offscreen_renderer=True,
        use_camera_obs=True, camera_names="agentview", camera_heights=64, camera_widths=64,
        control_freq=10, horizon=args.steps + 1,
    )
    low, high = env.action_spec
    rng = np.random.default_rng(0)
    seconds = []
    for _ in range(args.episodes):
        env.reset()
        start = time.perf_counter()
        for _ in range(args.steps):
            env.step(rng.uniform(low, high))
        seconds.append(time.perf_counter() - start)
    print(json.dumps({"robot": args.robot, "steps_per_s": args.steps * len(seconds) / sum(seconds),
                      "best_steps_per_s": args.steps / min(seconds),
                      "robosuite": robosuite.__version__,
                      "controller": "robosuite default (OSC_POSE)", "camera": "agentview 64x64",
                      "control_freq": 10}))


if __name__ == "__main__":
    main()
