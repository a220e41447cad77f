"""Simulated collection speed: trajectories/s and env steps/s per robot, against robosuite.

Each trajectory is the full collection path: reset (scene re-dressing, IK, 0.3 s of
settling physics), 30 blocking 0.1 s steps with autograsp exploration, rendering,
ground-truth annotations, H.264 encoding and the HDF5 write. Resets are counted in our
time and excluded from robosuite's, so the ratio is conservative.

    python benchmarks/bench_sim.py --robosuite-python /tmp/rs-venv/bin/python

robosuite 1.5.2 needs mujoco==3.3.7, so it runs in its own environment through
benchmarks/robosuite_baseline.py; without --robosuite-python the ratios are left out.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import ROOT, markdown_table, write_results  # noqa: E402

from robonet.sim import ROBOTS, CollectConfig, SceneRandomization  # noqa: E402
from robonet.sim.collection import Lab, LabPool  # noqa: E402

STEPS = 30
SETTINGS = {"1cam_64x64": ((64, 64), 1), "2cam_96x128": ((96, 128), 2)}
# robosuite's names for the robots it ships (Baxter is bimanual there: no one-arm peer).
ROBOSUITE_NAMES = {"panda": "Panda", "sawyer": "Sawyer", "kuka": "IIWA", "ur5e": "UR5e"}


def _config(robots: tuple[str, ...], setting: str, n: int, seed: int = 0) -> CollectConfig:
    size, cams = SETTINGS[setting]
    return CollectConfig(robots=robots, n_per_robot=n, seed=seed, steps=STEPS, image_size=size,
                         randomization=replace(SceneRandomization(), n_cams=(cams, cams)))


def one_process(robot: str, setting: str, n: int, out: Path) -> tuple[float, float]:
    """Seconds per trajectory in this process, robots already built: the mean, and the
    fastest single trajectory (the figure least disturbed by other work on the machine)."""
    config = _config((robot,), setting, n + 1)
    jobs = config.jobs(out)
    lab = Lab(config)
    lab.run(jobs[0])  # builds the scene(s) and the renderer
    times = []
    for job in jobs[1:]:
        start = time.perf_counter()
        lab.run(job)
        times.append(time.perf_counter() - start)
    return sum(times) / n, min(times)


def two_workers(robots: tuple[str, ...], setting: str, n: int, out: Path) -> float:
    """Seconds per trajectory with 2 warm worker processes."""
    config = _config(robots, setting, n, seed=1)
    warm = _config(robots, setting, 2, seed=2).jobs(out / "warm")
    jobs = config.jobs(out)
    with LabPool(config, 2) as pool:
        list(pool.imap(warm))
        start = time.perf_counter()
        list(pool.imap(jobs))
        return (time.perf_counter() - start) / len(jobs)


def robosuite_steps_per_s(python: str, robot: str) -> dict | None:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    cmd = [python, str(ROOT / "benchmarks" / "robosuite_baseline.py"), "--robot", robot,
           "--episodes", "6"]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env)
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"robosuite baseline for {robot} failed: {exc}", file=sys.stderr)
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="*", default=sorted(ROBOTS))
    parser.add_argument("--n", type=int, default=10, help="timed trajectories per robot, 1 process")
    parser.add_argument("--n2", type=int, default=12, help="per robot and setting, 2 workers")
    parser.add_argument("--mixed", type=int, default=50,
                        help="per robot in the mixed-lab run behind seconds_per_1000_traj")
    parser.add_argument("--robosuite-python", help="python of an env with robosuite 1.5.2")
    args = parser.parse_args()
    robots = tuple(args.robots)
    detail: dict = {"steps_per_traj": STEPS, "robots": {},
                    "load_average_at_start": os.getloadavg()}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for robot in robots:
            entry = {}
            for setting in SETTINGS:
                t1, best = one_process(robot, setting, args.n, out / f"{robot}-{setting}-1")
                t2 = two_workers((robot,), setting, args.n2, out / f"{robot}-{setting}-2")
                entry[setting] = {"traj_per_s_1proc": 1 / t1, "steps_per_s_1proc": STEPS / t1,
                                  "best_steps_per_s_1proc": STEPS / best,
                                  "traj_per_s_2workers": 1 / t2, "steps_per_s_2workers": STEPS / t2}
                print(f"{robot:7s} {setting}: 1 proc {STEPS / t1:6.1f} steps/s, "
                      f"2 workers {STEPS / t2:6.1f} steps/s", flush=True)
            detail["robots"][robot] = entry
        mixed = _config(robots, "1cam_64x64", args.mixed, seed=3)
        start = time.perf_counter()
        with LabPool(mixed, 2) as pool:
            list(pool.imap(mixed.jobs(out / "mixed")))
        elapsed = time.perf_counter() - start
    detail["load_average_at_end"] = os.getloadavg()
    n_mixed = args.mixed * len(robots)
    seconds_per_1000 = elapsed / n_mixed * 1000
    detail["mixed_lab"] = {"trajectories": n_mixed, "seconds": elapsed,
                           "includes": "worker start, scene builds, every trajectory written"}
    ratios = {}
    if args.robosuite_python:
        for robot in robots:
            if robot in ROBOSUITE_NAMES:
                theirs = robosuite_steps_per_s(args.robosuite_python, ROBOSUITE_NAMES[robot])
                if theirs:
                    ours = detail["robots"][robot]["1cam_64x64"]
                    entry = detail["robots"][robot]
                    entry["robosuite_steps_per_s"] = theirs["steps_per_s"]
                    entry["robosuite_best_steps_per_s"] = theirs["best_steps_per_s"]
                    entry["speedup_vs_robosuite_mean"] = (ours["steps_per_s_1proc"]
                                                          / theirs["steps_per_s"])
                    entry["speedup_vs_robosuite"] = (ours["best_steps_per_s_1proc"]
                                                     / theirs["best_steps_per_s"])
                    ratios[robot] = entry["speedup_vs_robosuite"]
    for robot in robots:
        e = detail["robots"][robot]
        rows.append([robot, e["1cam_64x64"]["best_steps_per_s_1proc"],
                     e["1cam_64x64"]["steps_per_s_1proc"], e["1cam_64x64"]["steps_per_s_2workers"],
                     e["1cam_64x64"]["traj_per_s_2workers"],
                     e["2cam_96x128"]["steps_per_s_1proc"], e["2cam_96x128"]["steps_per_s_2workers"],
                     e.get("robosuite_best_steps_per_s", "-"), e.get("robosuite_steps_per_s", "-"),
                     e.get("speedup_vs_robosuite", "-"), e.get("speedup_vs_robosuite_mean", "-")])
    table = markdown_table(
        ["robot", "64x64 steps/s best (1 proc)", "64x64 steps/s mean (1 proc)",
         "64x64 steps/s (2 workers)", "64x64 traj/s (2 workers)", "2x96x128 steps/s (1 proc)",
         "2x96x128 steps/s (2 workers)", "robosuite steps/s best", "robosuite steps/s mean",
         "speedup best", "speedup mean"], rows)
    print(table)
    print(f"mixed lab, 2 workers, one 64x64 camera: {n_mixed} trajectories in {elapsed:.1f} s "
          f"-> {seconds_per_1000:.0f} s per 1000")
    summary = {
        # The least favourable robot: every measured robot beats robosuite by at least this.
        "speedup_vs_robosuite": min(ratios.values()) if ratios else None,
        "seconds_per_1000_traj": seconds_per_1000,
    }
    notes = ("speedup_vs_robosuite is the smallest per-robot ratio of env steps/s in one "
             "process with one 64x64 camera, each side's fastest episode (ours include the "
             "reset and the file write, robosuite's exclude its reset); the mean-based ratio "
             "is beside it. The machine was shared with other work (load averages in the "
             "JSON). "
             f"seconds_per_1000_traj is extrapolated from {n_mixed} trajectories of a mixed lab "
             "(all robots), 2 workers, 30 steps, one 64x64 camera, worker start included.")
    path = write_results("sim", summary, detail, table, notes)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
