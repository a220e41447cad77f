"""The paper's transfer experiments in the simulated lab (robonet.experiments), run and reported.

Run: python benchmarks/bench_experiments.py [NAME ...] [--root runs/experiments] [--workers 2] [--seeds 0,1]

Runs whatever the named experiments (default: all) still lack, each piece cached and resumable
under --root, so the suite can be run piece by piece across sessions; then, for each task the
named experiments are on (reaching, pushing), writes its report (docs/experiments.md,
docs/experiments-push.md) with its charts, and benchmarks/results/experiments.json or
experiments_push.json with one summary key per comparison that every seed of both its cells
has finished (and its ``_se``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from common import ROOT, write_results

from robonet.errors import RoboNetError
from robonet.experiments.commands import DEFAULT_ROOT, chosen, parse_seeds
from robonet.experiments.report import REPORTS, RESULTS, reported_with, summarize, tasks_of, write_report
from robonet.experiments.runner import Workspace, run_experiments
from robonet.experiments.suite import EXPERIMENTS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"of {', '.join(EXPERIMENTS)} (default: all)")
    parser.add_argument("--root", default=str(ROOT / DEFAULT_ROOT))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", default=None, help="run only these seeds now (the report needs every seed)")
    args = parser.parse_args()
    ws = Workspace(Path(args.root))
    experiments = chosen(args.names)
    run_experiments(ws, experiments, parse_seeds(args.seeds), args.workers)
    for task in tasks_of(experiments):
        mine = [e for e in reported_with(experiments) if e.task == task]
        summary, detail = summarize(ws, mine)
        text = write_report(ws, ROOT / "docs", mine, detail)[REPORTS[task]]
        print(text)
        write_results(RESULTS[task], summary, detail, text,
                      f"The report with its charts: docs/{REPORTS[task]}. Summary keys appear as their cells finish.")


if __name__ == "__main__":
    try:
        main()
    except RoboNetError as exc:  # a diverged run, a bad name: one line, the finished pieces kept
        sys.exit(f"bench_experiments: {exc}")
