"""``robonet bench``: control benchmarks in the simulated lab.

Each benchmark module defines ``register(benches)``; heavy imports (MuJoCo, torch) happen
inside the command, so ``robonet --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib

_BENCH_MODULES = ["robonet.control.push_cli", "robonet.control.reach_cli"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="control benchmarks in the simulated lab")
    benches = p.add_subparsers(dest="bench", required=True, metavar="BENCH")
    for name in _BENCH_MODULES:
        importlib.import_module(name).register(benches)
