"""``rcast validate step-descent``: the paper's Fig. 5 validation (quasi-static vs dynamic mu(z))."""
from __future__ import annotations

import argparse
import time

import numpy as np

from rcast_jax.cli.common import enable_x64, out_dir, positive, progress_enabled
from rcast_jax.cli.progress import Progress
from rcast_jax.core.errors import ConfigError


def register(sub) -> None:
    p = sub.add_parser("validate", help="validation cases against independent references")
    vs = p.add_subparsers(dest="case", required=True)
    sd = vs.add_parser("step-descent", help="backing down a step: quasi-static vs dynamic mu(z) (paper Fig. 5)")
    sd.add_argument("--chassis", default="rb_val", help="chassis TOML file or name in configs/chassis (default rb_val)")
    sd.add_argument("--step-height", type=positive("--step-height", "[m]"), default=0.30, help="step height d [m]")
    sd.add_argument("--points", type=int, default=29, help="set points strictly inside (0, d) (>= 25)")
    sd.add_argument("--float32", action="store_true", help="run in float32 (default float64)")
    sd.add_argument("--out", required=True, help="output directory")
    sd.set_defaults(func=run_step_descent)


def run_step_descent(args: argparse.Namespace) -> int:
    enable_x64(not args.float32)
    from rcast_jax.analysis import quasistatic
    from rcast_jax.chassis import load_chassis
    from rcast_jax.io import provenance, write_csv, write_json
    from rcast_jax.reports import figures
    from rcast_jax.scenarios import step_descent

    if args.points < 1:
        raise ConfigError("<command line>", "--points", f"= {args.points} is out of range", ">= 1 (>= 25 for the validation)")
    cfg = load_chassis(args.chassis)
    d = float(args.step_height)
    settings = step_descent.StepDescentSettings(step_height=d, n_points=args.points)
    # fail fast on geometry before any dynamics: every set point must be quasi-statically reachable
    try:
        quasistatic.step_descent_curve(cfg, [0.0, d * 0.5], d)
    except ValueError as exc:
        raise ConfigError("<command line>", "--step-height",
                          f"= {d:g} m cannot be descended by chassis '{cfg.name}' ({cfg.source}) with its middle and "
                          f"front wheels on the upper level: {exc}",
                          "a step the rear wheels can reach, typically < the rear-to-middle wheel distance") from None
    out = out_dir(args.out)
    t0 = time.time()
    with Progress(settings.n_points, "step descent", enabled=progress_enabled()) as bar:
        res = step_descent.run(cfg, settings, progress=bar)
    wall = time.time() - t0
    diff = res.mu_dynamic - res.mu_quasistatic
    inside = (res.z > 0) & (res.z < d)
    max_diff = float(np.nanmax(np.abs(diff[inside])))
    meta = provenance(config=cfg, settings=settings)
    cols = ["z_m", "mu_quasistatic", "mu_dynamic", "z_measured_m", "mu_dynamic_std", "mu_quasistatic_at_measured_z",
            "max_penetration_m"]
    rows = zip(*(map(float, c) for c in (res.z, res.mu_quasistatic, res.mu_dynamic, res.z_measured,
                                          res.mu_dynamic_std, res.mu_quasistatic_measured, res.max_depth)))
    write_csv(out / "step_descent.csv", cols, rows, meta=meta)
    z_fine = np.linspace(d, 0.0, 301)[1:-1]
    mu_fine = quasistatic.step_descent_curve(cfg, z_fine, d)
    figures.step_descent(res.z, res.mu_quasistatic, res.mu_dynamic, d,
                         f"Step descent, d = {d:g} m, chassis {cfg.name}: max |diff| = {max_diff:.2e}",
                         out / "step_descent.png", meta=meta, z_fine=z_fine, mu_fine=mu_fine)
    summary = {
        "chassis": cfg.name, "step_height_m": d, "n_points": int(inside.sum()),
        "max_abs_mu_difference": max_diff,
        "mean_mu_difference": float(np.nanmean(diff[inside])),
        "max_abs_mu_difference_at_measured_z": float(np.nanmax(np.abs(res.mu_dynamic - res.mu_quasistatic_measured))),
        "max_abs_height_tracking_error_m": float(np.nanmax(np.abs(res.z_measured - res.z))),
        "max_penetration_m": float(np.nanmax(res.max_depth)),
        "tolerance": 0.01, "passed": bool(max_diff <= 0.01), "wall_time_s": wall,
    }
    write_json(out / "step_descent.json", summary, meta=meta)
    print(f"step descent ({cfg.name}, d = {d:g} m, {summary['n_points']} set points, {wall:.0f} s): "
          f"max |mu_dynamic - mu_quasistatic| = {max_diff:.2e} "
          f"({'within' if summary['passed'] else 'OUTSIDE'} 0.01); "
          f"max penetration {summary['max_penetration_m'] * 1e3:.3f} mm")
    print(f"wrote {out / 'step_descent.csv'}, {out / 'step_descent.png'}, {out / 'step_descent.json'}")
    return 0 if summary["passed"] else 1
