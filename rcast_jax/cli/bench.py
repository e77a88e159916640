"""``rcast bench``: throughput against batch size, compile time, memory, gradient cost, CPU baselines."""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

from rcast_jax.cli.common import out_dir


def register(sub) -> None:
    p = sub.add_parser("bench", help="benchmarks (writes DIR/bench.json and a throughput plot)")
    p.add_argument("--suite", default="all", help="comma list of rover,variants,testbed,fit,grad,sweep,build,baselines,discover "
                                                  "or 'all'")
    p.add_argument("--batch", default="1,64,1024,8192", help="batch sizes of the rover / testbed cases")
    p.add_argument("--variants-batch", default=None, help="batch sizes of the variants case (default: --batch)")
    p.add_argument("--testbed-batch", default=None, help="batch sizes of the testbed case (default: 16 x --batch)")
    p.add_argument("--steps", type=int, default=400, help="steps per timed rollout")
    p.add_argument("--fit-batch", type=int, default=256)
    p.add_argument("--sweep-variants", type=int, default=10000)
    p.add_argument("--build-variants", type=int, default=100000)
    p.add_argument("--baseline-steps", type=int, default=2000)
    p.add_argument("--cpu-batch", default="1,64,1024", help="batch sizes of the MJX-on-CPU baseline")
    p.add_argument("--discover-slips", type=int, default=10, choices=range(1, 11), metavar="1..10",
                   help="slips of the discover case's data sets (x 2 wheels x 2 loads x 5 trials: 10 -> 200 rows, 5 -> 100)")
    p.add_argument("--float32", action="store_true", help="float32 (default on GPU; float64 on CPU)")
    p.add_argument("--out", required=True)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import jax
    if not args.float32 and jax.devices()[0].platform == "cpu":
        jax.config.update("jax_enable_x64", True)
    from rcast_jax.bench import suites
    from rcast_jax.io import provenance, write_json

    suites_on = {"rover", "variants", "testbed", "fit", "grad", "sweep", "build", "baselines", "discover"} if args.suite == "all" else \
        set(args.suite.split(","))
    batches = [int(b) for b in args.batch.split(",")]
    out = out_dir(args.out)
    res = {"hardware": suites.hardware()}
    log = lambda *m: print(*m, flush=True)  # noqa: E731
    t0 = time.time()
    meta = provenance(settings={k: v for k, v in vars(args).items() if k != "func"})

    def save():  # after every case: a run stopped by a time limit keeps what it measured
        res["wall_time_s"] = time.time() - t0
        write_json(out / "bench.json", res, meta=meta)

    if "rover" in suites_on:
        log("rover: rb_val on soft soil, batch sweep", batches)
        res["rover"] = suites.rover_case(batches, steps=args.steps, progress=lambda b: log("  batch", b, "done"))
        save()
    if "variants" in suites_on:
        log("variants: chassis variants and soils differing per environment")
        vb = [int(b) for b in args.variants_batch.split(",")] if args.variants_batch else batches
        res["rover_variants"] = suites.rover_case(vb, steps=args.steps, variants=True)
        save()
    if "testbed" in suites_on:
        log("testbed: single-wheel testbed, batched")
        tb = [int(b) for b in args.testbed_batch.split(",")] if args.testbed_batch else [b * 16 for b in batches]
        res["testbed"] = suites.testbed_case(tb)
        save()
    if "fit" in suites_on:
        log("fit: one fit and a batch of fits")
        res["fit"] = suites.fit_case(args.fit_batch)
        save()
    if "discover" in suites_on:
        log(f"discover: rcast discover end to end on {20 * args.discover_slips}-row data sets (fresh process each, cold and warm cache)")
        import numpy as np
        pick = np.round(np.linspace(0, len(suites.DISCOVER_SLIPS) - 1, args.discover_slips)).astype(int)
        def partial(rows):
            res["discover"] = rows
            save()
        res["discover"] = suites.discover_case(slips=[suites.DISCOVER_SLIPS[i] for i in pick], on_row=partial)
        save()
    if "grad" in suites_on:
        log("grad: value_and_grad through 1000 steps")
        res["grad"] = suites.grad_case(batch=min(256, max(batches)), steps=1000)
        save()
    if "sweep" in suites_on:
        log(f"sweep: {args.sweep_variants} variants x 4 soils flat-drive shard")
        res["sweep_shard"] = suites.sweep_case(args.sweep_variants)
        kernel = [r for r in res.get("rover") or [] if r.get("env_steps_per_s")]
        if kernel:  # the kernel's figure at the batch nearest to the shard's
            near = min(kernel, key=lambda r: abs(math.log(r["batch"] / res["sweep_shard"]["envs"])))
            res["sweep_shard"]["kernel_env_steps_per_s"] = near["env_steps_per_s"]
            res["sweep_shard"]["kernel_batch"] = near["batch"]
            res["sweep_shard"]["end_to_end_over_kernel"] = res["sweep_shard"]["env_steps_per_s"] / near["env_steps_per_s"]
        save()
    if "build" in suites_on:
        log(f"build: a {args.build_variants}-variant batch from parameter arrays")
        res["build"] = suites.build_case(args.build_variants)
        save()
    if "baselines" in suites_on:
        log("baselines: C MuJoCo + numpy forces on every core")
        res["c_mujoco_numpy"] = suites.c_mujoco_baseline(args.baseline_steps)
        save()
        log("baselines: MJX on the CPU (subprocess, JAX_PLATFORMS=cpu)")
        env = dict(os.environ, JAX_PLATFORMS="cpu", CUDA_VISIBLE_DEVICES="", XLA_PYTHON_CLIENT_PREALLOCATE="false")
        code = (f"import json; from rcast_jax.bench import suites; "
                f"print('RESULT', json.dumps(suites.rover_case({[int(b) for b in args.cpu_batch.split(',')]}, "
                f"steps={args.steps})))")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        line = [x for x in r.stdout.splitlines() if x.startswith("RESULT ")]
        res["mjx_cpu"] = json.loads(line[-1][7:]) if line else {"error": r.stderr[-1000:]}
        save()
    res["ratios"] = _ratios(res)
    save()
    plotted = _plot(res, out / "bench_throughput.png")
    _print_table(res)
    print(f"wrote {out / 'bench.json'}" + (f", {out / 'bench_throughput.png'}" if plotted else ""))
    return 0


def _best(rows, key="env_steps_per_s"):
    vals = [r.get(key) for r in rows or [] if isinstance(r, dict) and r.get(key)]
    return max(vals) if vals else None


def _ratios(res) -> dict:
    out = {}
    gpu = _best(res.get("rover"))
    cpu_c = (res.get("c_mujoco_numpy") or {}).get("aggregate_steps_per_s")
    mjx_cpu = _best(res.get("mjx_cpu") if isinstance(res.get("mjx_cpu"), list) else None)
    if gpu and cpu_c:
        out["rover_best_over_c_mujoco_all_cores"] = gpu / cpu_c
    if gpu and mjx_cpu:
        out["rover_best_over_mjx_cpu"] = gpu / mjx_cpu
    if res.get("grad"):
        out["grad_cost_over_forward"] = res["grad"]["grad_over_forward"]
    return out


def _plot(res, path) -> bool:
    """The throughput plot; False (nothing written) when no case has a throughput or matplotlib is missing."""
    if not any(res.get(k) for k in ("rover", "rover_variants", "testbed", "mjx_cpu", "c_mujoco_numpy")):
        return False  # nothing with a throughput (e.g. only the discover suite ran)
    try:
        from rcast_jax.reports.figures import _plt, save
    except RuntimeError:
        return False
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    kind = res["hardware"]["device_kind"]
    for key, label, metric in (("rover", f"rb_val soft soil ({kind})", "env_steps_per_s"),
                               ("rover_variants", f"variants x soils ({kind})", "env_steps_per_s"),
                               ("testbed", f"single-wheel testbed ({kind})", "wheel_steps_per_s"),
                               ("mjx_cpu", "rb_val, MJX on the CPU", "env_steps_per_s")):
        rows = [r for r in res.get(key) or [] if isinstance(r, dict) and r.get(metric)]
        if rows:
            ax.loglog([r["batch"] for r in rows], [r[metric] for r in rows], "o-", label=label)
    c = res.get("c_mujoco_numpy")
    if c:
        ax.axhline(c["aggregate_steps_per_s"], color="k", ls="--",
                   label=f"C MuJoCo + numpy, {c['processes']} cores")
    ax.set_xlabel("batch size (environments)")
    ax.set_ylabel("steps per second")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title(f"rcast-jax throughput: {kind}, CPU {res['hardware']['cpu_model'][:40]}", fontsize=8)
    fig.tight_layout()
    save(fig, path)
    return True


def _print_table(res):
    print(f"hardware: {res['hardware']}")
    for key in ("rover", "rover_variants", "testbed", "mjx_cpu"):
        rows = res.get(key)
        if not isinstance(rows, list):
            continue
        print(f"{key}:")
        for r in rows:
            if "error" in r:
                print(f"  batch {r['batch']:>7}: {r['error']}")
                continue
            rate = r.get("env_steps_per_s") or r.get("wheel_steps_per_s")
            print(f"  batch {r['batch']:>7}: {rate:12.4g} steps/s, compile {r['compile_s']:.1f} s, run {r['run_s']:.3f} s"
                  f" (+-{r['spread_s']:.3f}), flops/step {r.get('flops_per_env_step', float('nan')):.3g}, "
                  f"peak mem {r.get('peak_device_bytes')}")
    for r in res.get("discover") or []:
        warm = f"{r['warm_wall_s']:.0f} s" if r.get("warm_wall_s") is not None else "-"
        print(f"discover {r['case']:>24}: {r['rows']} rows, cold {r['wall_s']:.0f} s, warm {warm}, "
              f"selected {r.get('selected')}"
              f" (exact: {r.get('exact')})")
    for key in ("fit", "grad", "sweep_shard", "build", "c_mujoco_numpy", "ratios"):
        if key in res:
            print(f"{key}: {res[key]}")
