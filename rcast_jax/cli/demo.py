"""``rcast demo``: the main job on built-in defaults; prints a summary and writes plots under results/."""
from __future__ import annotations

import argparse

from rcast_jax.cli import validate


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the built-in demo (step-descent validation; more as the project grows)")
    p.add_argument("--out", default="results/demo", help="output directory (default results/demo)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    ns = argparse.Namespace(chassis="rb_val", step_height=0.30, points=29, float32=False,
                            out=f"{args.out}/step_descent")
    return validate.run_step_descent(ns)
