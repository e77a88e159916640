"""``rcast sweep`` and ``rcast rank``."""
from __future__ import annotations

import argparse
import time

from rcast_jax.cli.common import out_dir, progress_enabled
from rcast_jax.cli.progress import Progress


def register(sub) -> None:
    p = sub.add_parser("sweep", help="run a sweep file: chassis variants x soils through scenarios (resumable)")
    p.add_argument("sweep_file")
    p.add_argument("--out", required=True)
    p.add_argument("--max-shards", type=int, default=None, help="stop after this many shards (resume later)")
    p.add_argument("--distributed", action="store_true",
                   help="multi-host: call jax.distributed.initialize() (Slurm and other launchers are detected) "
                        "and take every process_count-th shard")
    p.set_defaults(func=run_sweep)
    r = sub.add_parser("rank", help="ranking report (HTML + Markdown) of a finished sweep")
    r.add_argument("sweep_dir")
    r.add_argument("--out", required=True)
    r.add_argument("--top", type=int, default=10)
    r.set_defaults(func=run_rank)


def run_sweep(args: argparse.Namespace) -> int:
    import jax

    from rcast_jax.design.sweep import run_sweep as run
    from rcast_jax.design.sweepfile import load_sweep

    spec = load_sweep(args.sweep_file)  # every check happens here, before any compute
    index, count = 0, 1
    if args.distributed:
        jax.distributed.initialize()
        index, count = jax.process_index(), jax.process_count()
    out = out_dir(args.out)
    n_shards = -(-spec.samples // spec.shard_size)
    t0 = time.time()
    print(f"sweep {spec.name}: {spec.samples} variants x {max(len(spec.soils), 1)} soils, {n_shards} shards of "
          f"{spec.shard_size}, scenarios {', '.join(spec.scenarios)}, devices {jax.devices()}")
    with Progress(n_shards, f"sweep {spec.name}", enabled=progress_enabled()) as bar:
        summary = run(spec, out, progress=bar, max_shards=args.max_shards, process_index=index, process_count=count)
    print(f"sweep {spec.name}: ran {summary['ran']} shards in {time.time() - t0:.1f} s; "
          f"{'complete' if summary['complete'] else 'incomplete (run again to resume)'}; wrote {out}")
    return 0


def run_rank(args: argparse.Namespace) -> int:
    from rcast_jax.design.ranking import write_report
    out = out_dir(args.out)
    paths = write_report(args.sweep_dir, out, top=args.top)
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0
