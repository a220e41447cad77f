"""``robonet demo``: the main job end to end on an embedded default, nothing to download."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from robonet.catalog.catalog import Catalog
from robonet.catalog.commands import print_summary
from robonet.format.hdf5 import TrajectoryFile
from robonet.media import save_frames
from robonet.synthetic import write_dataset


def run_demo(out: Path, n: int, seed: int = 0) -> Path:
    """Write ``n`` trajectories, catalog them, print the summary, save one as a GIF."""
    data = out / "data"
    if data.exists():
        shutil.rmtree(data)
    print(f"[1/3] writing {n} trajectories to {data}")
    paths = write_dataset(data, n, seed=seed)
    print("[2/3] building the catalog")
    cat = Catalog.build(data)
    print_summary(cat)
    print("[3/3] saving camera 0 of one trajectory")
    with TrajectoryFile(paths[0]) as f:
        gif = save_frames(f.frames(0), out / "trajectory.gif")
    print(f"wrote {gif}")
    return gif


def _demo(args: argparse.Namespace) -> int:
    run_demo(Path(args.out), args.n, args.seed)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the main job end to end on embedded data")
    p.add_argument("--out", default="demo_out")
    p.add_argument("--n", type=int, default=20, help="trajectories to write")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_demo)
