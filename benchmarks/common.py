"""Shared by the benchmark scripts: timing, machine facts, results JSON and the docs page."""

from __future__ import annotations

import contextlib
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from robonet.atomic import atomic_path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
DOCS = ROOT / "docs" / "benchmarks"
SAMPLES = ROOT / ".." / "shared" / "robonet-samples"


def interleaved_medians(fns: dict[str, Callable[[], object]], repeat: int, warmup: int = 1) -> dict[str, float]:
    """Median wall time of each function, timed round-robin so that load drifting over the run
    hits every contender alike (the machines are shared and noisy)."""
    for fn in fns.values():
        for _ in range(warmup):
            fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: statistics.median(values) for name, values in times.items()}


def machine() -> dict:
    cpu, flags = "", []
    with contextlib.suppress(OSError, StopIteration):
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        cpu = next(line.split(":", 1)[1].strip() for line in lines if line.startswith("model name"))
        flags = next(line.split(":", 1)[1].split() for line in lines if line.startswith("flags"))
    from robonet.models.precision import cpu_bf16_flags

    # What bf16 costs depends on these (AMX ~3x fp32, AVX-512 BF16 ~2x, neither: 0.5x).
    return {"cpu": cpu or platform.processor(), "cores": os.cpu_count(), "python": sys.version.split()[0],
            "platform": platform.platform(), "bf16_flags": list(cpu_bf16_flags()), "avx512f": "avx512f" in flags}


def git_commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True).strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def suffixed(name: str) -> str:
    """``NAME``, or ``NAME_S`` with ``ROBONET_RESULTS_SUFFIX=S`` in the environment: the name of
    everything a benchmark writes (results, docs page, plots, GIF folders), so that an
    experiment is recorded beside the figures of what ships, not over them."""
    suffix = os.environ.get("ROBONET_RESULTS_SUFFIX", "").strip()
    return f"{name}_{suffix}" if suffix else name


def recorded_command(argv: list[str]) -> str:
    """A benchmark's command line as its results record it: ``python SCRIPT ARGS...``, the script
    relative to the checkout."""
    return "python " + " ".join([os.path.relpath(argv[0], ROOT), *argv[1:]])


def write_results(name: str, summary: dict, detail: dict, table: str, notes: str = "") -> Path:
    """Write benchmarks/results/NAME.json and the docs page docs/benchmarks/NAME.md (both
    :func:`suffixed`)."""
    name = suffixed(name)
    RESULTS.mkdir(parents=True, exist_ok=True)
    DOCS.mkdir(parents=True, exist_ok=True)
    command = recorded_command(sys.argv)
    # Other work on these shared cores slows every figure; the 1-minute load says how much.
    payload = {"summary": summary, "detail": detail, "command": command, "machine": machine(),
               "load_average_after": os.getloadavg()[0],
               "commit": git_commit(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    out = RESULTS / f"{name}.json"
    # A run stopped while writing must not leave half a results file that others read as a row.
    with atomic_path(out, ".json") as tmp:
        Path(tmp).write_text(json.dumps(payload, indent=2) + "\n")
    page = [f"# Benchmark: {name}", "", f"Produced by `{command}` on {payload['machine']['cpu']} "
            f"({payload['machine']['cores']} cores), {payload['date']}, commit {payload['commit']}.", "",
            table, ""]
    if notes:
        page += [notes, ""]
    if (DOCS / f"{name}.png").exists():
        page += [f"![{name}]({name}.png)", ""]
    (DOCS / f"{name}.md").write_text("\n".join(page))
    return out


def bar_chart(name: str, groups: list[str], series: dict[str, list[float]], ylabel: str,
              log: bool = False) -> Path:
    """Grouped bars, one colour per series, saved as docs/benchmarks/NAME.png (:func:`suffixed`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(max(6, 1.3 * len(groups)), 3.5))
    x = np.arange(len(groups))
    width = 0.8 / len(series)
    for i, (label, values) in enumerate(series.items()):
        ax.bar(x + (i - (len(series) - 1) / 2) * width, values, width, label=label)
    ax.set_xticks(x, groups, rotation=20 if len(groups) > 5 else 0, ha="right" if len(groups) > 5 else "center",
                  fontsize=7)
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)
    fig.tight_layout()
    DOCS.mkdir(parents=True, exist_ok=True)
    out = DOCS / f"{suffixed(name)}.png"
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def markdown_table(header: list[str], rows: list[list]) -> str:
    def fmt(v: object) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def roc_auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """The probability that a random positive scores above a random negative (ties count half);
    NaN without both."""
    pos, neg = scores[positive], np.sort(scores[~positive])
    if not len(pos) or not len(neg):
        return float("nan")
    below = np.searchsorted(neg, pos, side="left")
    tied = np.searchsorted(neg, pos, side="right") - below
    return float((below + tied / 2).sum() / (len(pos) * len(neg)))


def trajectory_files(folders: list[str], missing: str) -> list[Path]:
    """Every trajectory file in ``folders``, in order (as :func:`robonet.format.hdf5.iter_files`
    finds them); a folder with none ends the benchmark in one line, ``missing`` after its name."""
    from robonet.format.hdf5 import iter_files

    files: list[Path] = []
    for folder in map(Path, folders):
        found = [Path(p) for p in iter_files(folder)] if folder.is_dir() else []
        if not found:
            raise SystemExit(f"{folder}: {missing}")
        files += found
    return files
