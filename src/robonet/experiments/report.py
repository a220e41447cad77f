"""The suite's figures from what the runner left on disk: per-cell tables, the comparisons
with bootstrap standard errors, a verdict against the paper's direction, bar charts and the
markdown report. Nothing here trains or simulates; a cell not yet run is reported as such
and contributes no figure."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from robonet.experiments.runner import Workspace, read_json
from robonet.experiments.spec import Cell, Comparison, Evaluation, Experiment

if TYPE_CHECKING:
    from robonet.experiments.suite import Recipe

BOOTSTRAP = 4000
METRICS = ("success", "final_distance_cm")


@dataclass
class CellResult:
    """A cell's episodes on one view: (seeds, tasks) arrays, or None where not all seeds ran."""

    cell: Cell
    evaluation: Evaluation
    seeds: tuple[int, ...]
    success: np.ndarray | None
    final_distance_cm: np.ndarray | None
    cpu_minutes: float | None  # training, per seed, the pretraining it starts from included

    @property
    def complete(self) -> bool:
        return self.success is not None


def _episodes(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    found = read_json(path)
    if found is None:
        return None
    episodes = found["episodes"]
    return (np.array([e["success"] for e in episodes], float),
            np.array([e["final_distance"] * 100 for e in episodes], float))


def cell_results(ws: Workspace, exp: Experiment, cell: Cell) -> list[CellResult]:
    results = []
    for e in cell.evaluations:
        runs = [_episodes(ws.evaluation(cell.training, s, e)) for s in exp.seeds]
        done = [ws.done(t, s) for t in cell.training.runs() for s in exp.seeds]
        cpu = (sum(d["seconds"] * d["threads"] for d in done) / 60 / len(exp.seeds)
               if all(d is not None for d in done) else None)
        if any(r is None for r in runs):
            results.append(CellResult(cell, e, exp.seeds, None, None, cpu))
        else:
            results.append(CellResult(cell, e, exp.seeds, np.stack([r[0] for r in runs]),
                                      np.stack([r[1] for r in runs]), cpu))
    return results


def bootstrap_difference(a: np.ndarray, b: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """Mean of ``a`` minus mean of ``b`` (both (seeds, tasks), the same tasks for each seed) and
    its standard error from a two-level paired bootstrap: seeds drawn with replacement, then
    tasks, the same draws for both, so task difficulty cancels and seed spread counts."""
    if a.shape != b.shape or a.ndim != 2:
        raise ValueError(f"two (seeds, tasks) arrays of one shape are compared, got {a.shape} and {b.shape}")
    rng = np.random.default_rng(seed)
    s, t = a.shape
    si = rng.integers(0, s, (BOOTSTRAP, s))[:, :, None]
    ti = rng.integers(0, t, (BOOTSTRAP, t))[:, None, :]
    diffs = (a[si, ti] - b[si, ti]).mean(axis=(1, 2))
    return float(a.mean() - b.mean()), float(diffs.std(ddof=1))


def bootstrap_mean(a: np.ndarray, seed: int = 0) -> tuple[float, float]:
    return bootstrap_difference(a, np.zeros_like(a), seed)


def verdict(value: float, se: float, paper: float | None) -> str:
    """Whether the lab agrees with the paper's direction, at two standard errors."""
    if paper is None:
        return "no paper figure"
    if abs(value) < 2 * se:
        return "not resolved (within 2 s.e. of no difference)"
    return "holds" if np.sign(value) == np.sign(paper) else "reversed"


def compare(results: dict[str, list[CellResult]], comparison: Comparison) -> dict | None:
    """``comparison`` from an experiment's cell results (cell name -> one per view), or None
    where either cell is not complete."""
    def result(name: str) -> CellResult:
        return next(r for r in results[name] if r.evaluation.view == comparison.view)

    a, b = result(comparison.a), result(comparison.b)
    if not (a.complete and b.complete):
        return None
    value, se = bootstrap_difference(getattr(a, comparison.metric), getattr(b, comparison.metric))
    return {"key": comparison.key, "value": value, "se": se, "paper": comparison.paper,
            "verdict": verdict(value, se, comparison.paper), "a": comparison.a, "b": comparison.b,
            "view": comparison.view, "metric": comparison.metric}


def baseline(ws: Workspace, policy: str, evaluation: Evaluation) -> dict | None:
    found = _episodes(ws.baseline(policy, evaluation))
    return None if found is None else {"success": float(found[0].mean()), "final_distance_cm": float(found[1].mean())}


def summarize(ws: Workspace, experiments: Sequence[Experiment]) -> tuple[dict, dict]:
    """The summary (each comparison that could be computed, ``key`` and ``key_se``) and the
    detail (every cell's per-seed figures, baselines, CPU minutes)."""
    summary, detail = {}, {}
    for exp in experiments:
        rows = []
        results = {cell.name: cell_results(ws, exp, cell) for cell in exp.cells}
        for cell in exp.cells:
            for r in results[cell.name]:
                row = {"cell": cell.name, "view": r.evaluation.view, "cameras": list(r.evaluation.cameras),
                       "data": [t.data.describe() for t in cell.training.runs()],
                       "steps": [t.steps for t in cell.training.runs()], "cpu_minutes_per_seed": r.cpu_minutes,
                       "paper": exp.paper.get(cell.name), "complete": r.complete}
                if r.complete:
                    for metric in METRICS:
                        values = getattr(r, metric)
                        row[metric], row[f"{metric}_se"] = bootstrap_mean(values)
                        row[f"{metric}_per_seed"] = values.mean(axis=1).tolist()
                    row["tasks_per_seed"] = int(r.success.shape[1])
                row["random"] = baseline(ws, "random", r.evaluation.baseline)
                row["oracle"] = baseline(ws, "oracle", r.evaluation.baseline)
                rows.append(row)
        comparisons = [c for c in (compare(results, c) for c in exp.comparisons) if c is not None]
        for c in comparisons:
            summary[c["key"]], summary[f"{c['key']}_se"] = c["value"], c["se"]
        detail[exp.name] = {"title": exp.title, "question": exp.question, "seeds": list(exp.seeds), "rows": rows,
                            "comparisons": comparisons}
    return summary, detail


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x:.0%}"


def chart(exp: Experiment, rows: list[dict], path: Path) -> Path | None:
    """Success and final distance per cell and view, with bootstrap standard errors."""
    rows = [r for r in rows if r["complete"]]
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    views = list(dict.fromkeys(r["view"] for r in rows))
    cells = list(dict.fromkeys(r["cell"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(max(11.0, 2.4 * len(cells)), 4.2))
    width = 0.8 / len(views)
    for ax, metric, label in zip(axes, METRICS, ("success rate", "final distance to goal (cm)"), strict=True):
        for i, view in enumerate(views):
            mine = {r["cell"]: r for r in rows if r["view"] == view}
            xs = [j + (i - (len(views) - 1) / 2) * width for j, c in enumerate(cells) if c in mine]
            ax.bar(xs, [mine[c][metric] for c in cells if c in mine], width,
                   yerr=[mine[c][f"{metric}_se"] for c in cells if c in mine], capsize=3, label=f"{view} view")
        ax.set_xticks(range(len(cells)), [textwrap.fill(c, 18) for c in cells], fontsize=7)
        ax.set_ylabel(label)
        ax.legend(fontsize=7)
    fig.suptitle(exp.title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def markdown(experiments: Sequence[Experiment], detail: dict, charts: dict[str, str]) -> str:
    """The report's body: what holds, then per experiment its question, table, comparisons and chart."""
    out = ["## What holds in the lab", ""]
    for exp in experiments:
        judged = [c for c in detail[exp.name]["comparisons"] if c["paper"] is not None]
        if not judged:
            out.append(f"- **{exp.title}**: not finished yet.")
        for c in judged:
            out.append(f"- **{exp.title}**, `{c['key']}` ({c['a']} minus {c['b']}): {c['verdict']}.")
    out.append("")
    for exp in experiments:
        d = detail[exp.name]
        spent = list({r["cell"]: r["cpu_minutes_per_seed"] for r in d["rows"]
                      if r["cpu_minutes_per_seed"] is not None}.values())
        out += [f"## {exp.title}", "", d["question"], "",
                "| cell | view | data | steps | success | final distance (cm) | per seed | random / oracle | "
                "CPU min per seed | paper |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in d["rows"]:
            base = (f"{_pct((r['random'] or {}).get('success'))} / {_pct((r['oracle'] or {}).get('success'))}")
            if r["complete"]:
                figures = (f"{r['success']:.0%} ± {r['success_se']:.0%} | {r['final_distance_cm']:.1f} ± "
                           f"{r['final_distance_cm_se']:.1f} | "
                           + ", ".join(f"{s:.0%}" for s in r["success_per_seed"]))
            else:
                figures = "not run yet | | "
            cpu = "-" if r["cpu_minutes_per_seed"] is None else f"{r['cpu_minutes_per_seed']:.0f}"
            out.append(f"| {r['cell']} | {r['view']} ({', '.join(r['cameras'])}) | {' then '.join(r['data'])} | "
                       f"{' + '.join(map(str, r['steps']))} | {figures} | {base} | {cpu} | {r['paper'] or ''} |")
        out.append("")
        if spent:
            out += [f"Training CPU time, one seed of each cell (its pretraining counted in every cell that starts from "
                    f"it): {sum(spent) / 60:.1f} core-hours.", ""]
        if d["comparisons"]:
            out += ["| figure | lab | paper | verdict |", "|---|---|---|---|"]
            for c in d["comparisons"]:
                unit = " cm" if c["metric"] == "final_distance_cm" else ""
                scale = 1 if unit else 100
                paper = "-" if c["paper"] is None else f"{c['paper'] * scale:+.1f}{unit or ' pts'}"
                out.append(f"| `{c['key']}` ({c['a']} minus {c['b']}, {c['view']}) | "
                           f"{c['value'] * scale:+.1f} ± {c['se'] * scale:.1f}{unit or ' pts'} | {paper} | "
                           f"{c['verdict']} |")
            out.append("")
        if exp.name in charts:
            out += [f"![{exp.title}]({charts[exp.name]})", ""]
    return "\n".join(out)


REPORTS = {"reach": "experiments.md", "push": "experiments-push.md"}  # one report per task, in docs/
RESULTS = {"reach": "experiments", "push": "experiments_push"}  # benchmarks/results/NAME.json


def _scaled(r: Recipe, samples: str, source: str) -> str:
    fewest = (f" (and {r.fewest}, beyond the paper's rows, with the pretrained model given no target data at all)"
              if r.fewest else "; beyond the paper's rows, the pretrained model given no target data at all")
    lr = f"at lr {r.lr:g}" if r.lr else "at the model's default learning rate"
    return (f"Pretraining: {r.pretrain_per_robot} {samples} of each other robot (the paper: RoboNet's roughly "
            f"160,000 trajectories of 7 robots); target data: {r.few} {samples} for the paper's 400 and {r.many} "
            f"for its 1,800{fewest}. Each run trains {r.steps} steps of batch {r.batch_size} {lr} from scratch, or "
            f"fine-tunes {r.finetune_steps} steps at lr {r.finetune_lr:g} after a {r.steps}-step pretraining. "
            f"{source}")


def header(task: str = "reach") -> str:
    from robonet.experiments import suite

    if task == "push":
        r = suite.PUSH
        measured = (
            "Designated-pixel pushing with the object model (`robonet object`, issue 12's pushing planner): "
            f"`robonet bench push`'s seeded tasks, camera `{r.cameras[0]}` (the viewpoint cells: also "
            f"{len(suite.PUSH_VIEWS) - 1} views round it, and {len(suite.PUSH_HELDOUT_VIEWS)} held out between "
            "them, at elevations their titles give), 48x64 planning frames, 15 steps, the "
            "object 12 cm from its goal, success within 5 cm. The learned planner is the shipped `push-object`'s: "
            f"CEM 60 x 3, horizon 8, steps of {r.step * 100:g} cm, its cost the object's distance plus push weight "
            f"{r.push_weight:g} and path weight {r.push_path_weight:g}; the oracle plans in the simulator with the "
            f"same cost (at the benchmark's 6 cm step) on the first {r.baseline_tasks} tasks of each robot, random "
            f"actions on as many. {r.eval_tasks} tasks per cell and seed. The object model predicts the designated "
            "pixel's motion under the commanded tool path, not frames: the paper's visual foresight predicted "
            "video, so the columns compare a claim's direction, not its numbers.")
        scaled = _scaled(r, "pushing starts", "A start is the oracle planner's first decision at a task of the "
                         f"training seed ({suite.MOTION_DATA_SEED}, apart from the benchmark's): its 180 sampled "
                         "sequences, each labelled by the simulator. The model's predicted step is bounded at "
                         f"{r.step_bound:g} px (docs/models.md, round 27). Viewpoints: {r.pretrain_per_robot} "
                         f"sawyer starts, start i seen by view i mod {len(suite.PUSH_VIEWS)} (of the "
                         "experiment's) or all by "
                         f"`{r.cameras[0]}`.")
        title = "# The paper's experiments in the simulated lab: pushing"
    else:
        measured = (
            "Goal-image reaching with the inverse model (`robonet bench reach`'s tasks and controller), in the "
            "plain reaching lab, 48x64 frames, 15 steps, success within 5 cm of the goal. The paper's figures are "
            "visual foresight on real robots (pushing and grasping); the pushing cells are in "
            f"[{REPORTS['push']}]({REPORTS['push']}), with the object model in place of a video model, so the "
            "columns compare a claim's direction, not its numbers.")
        scaled = _scaled(suite.REACH, "trajectories", f"Viewpoints: {suite.VIEW_TRAJECTORIES} sawyer trajectories. "
                         "Trajectories: 30 steps of RoboNet's exploration, filmed by every camera of their "
                         "selection.")
        title = "# The paper's experiments in the simulated lab"
    return "\n".join([
        title,
        "",
        "Written by `robonet experiment report` (and `robonet experiment run`, "
        "`benchmarks/bench_experiments.py`) from what the runner has finished; a cell not yet run says so "
        "and gives no figure. Do not edit by hand: rerun the report.",
        "",
        f"**What is measured.** {measured}",
        "",
        f"**Scaled for a 2-core CPU.** {scaled}",
        "",
        "**Error bars** are bootstrap standard errors over seeds and tasks (two levels, paired between the cells "
        "of a comparison: the same tasks). A verdict says whether the lab's difference has the paper's sign at "
        "two standard errors.",
        "",
    ])


def tasks_of(experiments: Sequence[Experiment]) -> list[str]:
    """The tasks of ``experiments``, in the order of :data:`REPORTS`."""
    return [t for t in REPORTS if any(e.task == t for e in experiments)]


def reported_with(experiments: Sequence[Experiment]) -> list[Experiment]:
    """Every experiment of the suite that shares a report with one of ``experiments``: a
    report holds every experiment of its task, run or not."""
    from robonet.experiments.suite import EXPERIMENTS

    tasks = tasks_of(experiments)
    return [e for e in EXPERIMENTS.values() if e.task in tasks]


def write_report(ws: Workspace, docs: Path, experiments: Sequence[Experiment] | None = None,
                 detail: dict | None = None) -> dict[str, str]:
    """From what is done, one report per task of ``experiments`` (default: the whole suite),
    docs/experiments.md for reaching and docs/experiments-push.md for pushing, with their
    charts docs/experiments/NAME.png (``detail``: what :func:`summarize` gave for
    ``experiments``, if the caller has it). Returns each report's markdown by file name."""
    from robonet.atomic import atomic_path
    from robonet.experiments.suite import EXPERIMENTS

    experiments = list(EXPERIMENTS.values()) if experiments is None else list(experiments)
    if detail is None:
        _, detail = summarize(ws, experiments)
    docs.mkdir(parents=True, exist_ok=True)
    written = {}
    for task in tasks_of(experiments):
        mine = [e for e in experiments if e.task == task]
        charts = {}
        for exp in mine:
            path = chart(exp, detail[exp.name]["rows"], docs / "experiments" / f"{exp.name}.png")
            if path is not None:
                charts[exp.name] = f"experiments/{exp.name}.png"
        text = header(task) + markdown(mine, detail, charts)
        with atomic_path(docs / REPORTS[task], ".md") as tmp:
            Path(tmp).write_text(text)
        written[REPORTS[task]] = text
    return written
