"""``robonet bench control``: designated-pixel pushing with random, oracle and learned planners."""

from __future__ import annotations

import argparse


def _run(args: argparse.Namespace) -> int:
    raise NotImplementedError


def register(benches: argparse._SubParsersAction) -> None:
    p = benches.add_parser("control", help="object pushing by visual MPC: random / oracle / learned")
    p.set_defaults(func=_run)
