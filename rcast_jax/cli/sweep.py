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
                   help="multi-host: call jax.distributed.initialize() (Slurm and other launchers are detected, or "
                        "give --coordinator, --num-processes, --process-id) and take every process_count-th shard")
    p.add_argument("--coordinator", default=None, help="with --distributed: HOST:PORT of process 0's coordinator")
    p.add_argument("--num-processes", type=int, default=None, help="with --distributed: number of processes")
    p.add_argument("--process-id", type=int, default=None, help="with --distributed: this process's id (0 ...)")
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
        explicit = {k: v for k, v in (("coordinator_address", args.coordinator), ("num_processes", args.num_processes),
                                      ("process_id", args.process_id)) if v is not None}
        jax.distributed.initialize(**explicit)
        index, count = jax.process_index(), jax.process_count()
        # every array of this process lives on its own devices (mjx.put_model, for one, would otherwise put
        # the model on jax.devices()[0], process 0's device)
        jax.config.update("jax_default_device", jax.local_devices()[0])
    out = out_dir(args.out)
    t0 = time.time()
    print(f"sweep {spec.name}: {spec.samples} variants x {max(len(spec.soils), 1)} soils, scenarios "
          f"{', '.join(spec.scenarios)}, shard size {spec.shard_size or 'from the device'}, devices {jax.devices()}",
          flush=True)
    log = (lambda m: print(f"sweep {spec.name}: {m}", flush=True)) if progress_enabled() else None
    with Progress(1, f"sweep {spec.name} (env-steps)", enabled=progress_enabled()) as bar:
        summary = run(spec, out, progress=bar, max_shards=args.max_shards, process_index=index, process_count=count,
                      log=log)
    wall = time.time() - t0
    rate = summary["env_steps"] / wall if wall > 0 else float("nan")
    print(f"sweep {spec.name}: ran {summary['ran']} of {summary['n_shards']} shards of {summary['shard_size']} in "
          f"{wall:.1f} s ({rate:.3g} env-steps/s end to end); "
          f"{'complete' if summary['complete'] else 'incomplete (run again to resume)'}; wrote {out}")
    return 0


def run_rank(args: argparse.Namespace) -> int:
    from rcast_jax.design.ranking import write_report
    out = out_dir(args.out)
    paths = write_report(args.sweep_dir, out, top=args.top)
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0
