"""``robonet experiment list|run|report``: the paper's experiments in the simulated lab."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from robonet.errors import ConfigError
from robonet.flags import comma_list

if TYPE_CHECKING:
    from robonet.experiments.spec import Experiment

DEFAULT_ROOT = "runs/experiments"


def chosen(names: list[str]) -> list[Experiment]:
    """The named experiments ([] or ["all"]: every one)."""
    from robonet.experiments.suite import EXPERIMENTS

    if names in ([], ["all"]):
        return list(EXPERIMENTS.values())
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        raise ConfigError(f"unknown experiment {', '.join(unknown)}; known: {', '.join(EXPERIMENTS)} (or all)")
    return [EXPERIMENTS[n] for n in names]


def parse_seeds(text: str | None) -> tuple[int, ...] | None:
    """``--seeds``: comma-separated integers, or None for each experiment's own."""
    if text is None:
        return None
    try:
        return tuple(int(s) for s in comma_list(text))
    except ValueError:
        raise ConfigError(f"--seeds takes comma-separated integers, got {text!r}") from None


def _list(args: argparse.Namespace) -> int:
    from robonet.experiments.runner import Workspace

    ws = Workspace(Path(args.root))
    for exp in chosen([]):
        print(f"{exp.name}: {exp.title}")
        for cell in exp.cells:
            trained = sum(ws.done(cell.training, s) is not None for s in exp.seeds)
            evaluated = sum(ws.evaluation(cell.training, s, e).exists() for s in exp.seeds for e in cell.evaluations)
            total = len(exp.seeds) * len(cell.evaluations)
            state = "done" if evaluated == total else f"trained {trained}/{len(exp.seeds)} seeds, " \
                                                      f"evaluated {evaluated}/{total}"
            print(f"  {cell.name:<48} {state}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from robonet.experiments.report import reported_with, write_report
    from robonet.experiments.runner import Workspace, run_experiments

    experiments = chosen(args.names)
    if args.workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {args.workers}")
    ws = Workspace(Path(args.root))
    run_experiments(ws, experiments, parse_seeds(args.seeds), args.workers)
    _show(write_report(ws, Path(args.docs), reported_with(experiments)), Path(args.docs))
    return 0


def _report(args: argparse.Namespace) -> int:
    from robonet.experiments.report import reported_with, write_report
    from robonet.experiments.runner import Workspace

    root = Path(args.root)
    experiments = chosen(args.names)
    if not root.is_dir():  # a mistyped root would otherwise overwrite the report with "not run yet"
        raise ConfigError(f"{root}: no experiments here (robonet experiment run --root {root} makes them)")
    _show(write_report(Workspace(root), Path(args.docs), reported_with(experiments)), Path(args.docs))
    return 0


def _show(reports: dict[str, str], docs: Path) -> None:
    """Each report's verdicts; the tables are in the files."""
    for name, text in reports.items():
        print(text.split("## What holds in the lab", 1)[1].split("\n## ", 1)[0].strip())
        print(f"wrote {docs / name} (tables, charts in {docs / 'experiments'})")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("experiment", help="the paper's transfer experiments in the simulated lab (resumable, cached)")
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    for name, func, text in (("list", _list, "the experiments, their cells and what is done"),
                             ("run", _run, "run what is not done yet, then write the report"),
                             ("report", _report, "write the report from what is done")):
        q = verbs.add_parser(name, help=text)
        q.add_argument("--root", default=DEFAULT_ROOT, help="where data, runs and results are kept")
        if name != "list":
            q.add_argument("names", nargs="*", metavar="NAME",
                           help=f"experiments to {name} (default: all; a report holds every experiment of its task)")
        if name == "run":
            q.add_argument("--workers", type=int, default=2, help="processes (collection, training, episodes)")
            q.add_argument("--seeds", default=None, help="comma-separated seeds instead of each experiment's")
        if name != "list":
            q.add_argument("--docs", default="docs", help="folder for experiments.md and its charts")
        q.set_defaults(func=func)
