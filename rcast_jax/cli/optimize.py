"""``rcast optimize FILE.toml --out DIR``: gradient-based chassis optimisation of a sweep file's space
(its ``[optimize]`` table), resumable; ``--sweep DIR`` compares with a finished sweep of the same space."""
from __future__ import annotations

import argparse
import time

from rcast_jax.cli.common import out_dir, progress_enabled
from rcast_jax.cli.progress import Progress


def register(sub) -> None:
    p = sub.add_parser("optimize", help="gradient-based chassis optimisation of a sweep file's space ([optimize] table)")
    p.add_argument("sweep_file")
    p.add_argument("--out", required=True)
    p.add_argument("--sweep", default=None, help="a finished `rcast sweep` directory of the same space: the report "
                   "shows its designs beside the optimised ones and compares the best and the simulated cost")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import jax

    from rcast_jax.design.optimize import run_optimize
    from rcast_jax.design.sweepfile import load_sweep

    spec = load_sweep(args.sweep_file)  # every check happens here, before any compute
    if spec.optimize is None:
        from rcast_jax.core.errors import ConfigError
        raise ConfigError(spec.source, "optimize", "is missing: rcast optimize needs an [optimize] table",
                          "objective = 'COLUMN:max|min' (or [optimize.weights]), constraints, starts, steps")
    o = spec.optimize
    out = out_dir(args.out)
    t0 = time.time()
    print(f"optimize {spec.name}: {len(spec.parameters)} parameters, {o.starts} starts x {o.steps} steps "
          f"({o.optimizer}), soils {', '.join(spec.soils) or '-'}, devices {jax.devices()}", flush=True)
    log = (lambda m: print(f"optimize {spec.name}: {m}", flush=True)) if progress_enabled() else None
    with Progress(o.steps, f"optimize {spec.name} (steps)", enabled=progress_enabled()) as bar:
        s = run_optimize(spec, out, progress=bar, log=log, sweep_dir=args.sweep)
    best = next((d for d in s["best"] if d["feasible"]), None)
    print(f"optimize {spec.name}: {time.time() - t0:.1f} s; best feasible J = "
          f"{best['objective']:.6g}" if best else f"optimize {spec.name}: no feasible design found", flush=True)
    c = s["cost"]
    print(f"optimize {spec.name}: {c['env_steps']:.4g} env-steps ({c['forward_rows']} forward + "
          f"{c['gradient_rows']} gradient evaluations at {c['gradient_cost_ratio']:.3g}x)", flush=True)
    if "sweep" in s:
        sw = s["sweep"]
        print(f"optimize {spec.name}: sweep {sw['dir']}: best feasible J = {sw.get('best_objective', float('nan')):.6g} "
              f"of {sw['variants']} designs, {sw['env_steps']:.4g} env-steps; optimiser/sweep env-steps "
              f"{sw['env_steps_ratio']:.3g}; optimised beats sweep: {sw.get('optimised_beats_sweep')}", flush=True)
    print(f"wrote {out / 'optimize.json'}, {', '.join(s['report'])}, {out / 'designs'}")
    return 0
