"""``rcast validate step-descent``: the paper's Fig. 5 validation (quasi-static vs dynamic mu(z))."""
from __future__ import annotations

import argparse
import dataclasses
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
    ft = vs.add_parser("five-treads", help="the paper's five wheel treads on a dry sand (single-wheel testbed)")
    ft.add_argument("--soil", default="dry_sand", help="library soil or TOML file (default dry_sand)")
    ft.add_argument("--loads", default="15,30,60", help="vertical loads [N], comma-separated (paper: not stated)")
    ft.add_argument("--slips", default="0.1,0.2,0.3,0.4,0.5,0.6,0.7")
    ft.add_argument("--effects", default="grouser_thrust")
    ft.add_argument("--mode", choices=("steady", "dynamic", "both"), default="both",
                    help="both: run both paths and tabulate their agreement")
    ft.add_argument("--trials", type=int, default=3)
    ft.add_argument("--out", required=True)
    ft.set_defaults(func=run_five_treads)
    fr = vs.add_parser("fit-recovery", help="synthetic recovery of soil parameters (known truth + noise, batched)")
    fr.add_argument("--seeds", type=int, default=20)
    fr.add_argument("--truth", default="lete_sand")
    fr.add_argument("--init", default="dry_sand")
    fr.add_argument("--out", required=True)
    fr.set_defaults(func=run_fit_recovery)


def run_step_descent(args: argparse.Namespace) -> int:
    enable_x64(not args.float32)
    from rcast_jax.analysis import quasistatic
    from rcast_jax.chassis import load_chassis
    from rcast_jax.io import provenance, write_csv, write_json
    from rcast_jax.reports import figures
    from rcast_jax.scenarios import step_descent

    if args.points < 1:
        raise ConfigError("<command line>", "--points", f"= {args.points} is out of range", ">= 1 (>= 25 for the validation)")
    from rcast_jax.chassis import families
    cfg = load_chassis(args.chassis)
    qcfg = families.family(cfg.family).quasistatic_config(cfg)
    d = float(args.step_height)
    settings = step_descent.StepDescentSettings(step_height=d, n_points=args.points)
    # fail fast on geometry before any dynamics: every set point must be quasi-statically reachable
    try:
        quasistatic.step_descent_curve(qcfg, [0.0, d * 0.5], d)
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
    mu_fine = quasistatic.step_descent_curve(qcfg, z_fine, d)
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


def run_five_treads(args: argparse.Namespace) -> int:
    enable_x64(True)
    from rcast_jax.cli.testbed import float_list
    from rcast_jax.io import provenance
    from rcast_jax.reports import figures
    from rcast_jax.scenarios import testbed, treads
    from rcast_jax.terramechanics import ModelSpec, load_soil
    from rcast_jax.terramechanics.effects import check_names
    from rcast_jax.wheeldata import write_csv

    loads = float_list("--loads", 1e-9)(args.loads)
    slips = float_list("--slips", -1.0, 1.0, hi_open=True)(args.slips)
    soil = load_soil(args.soil)
    spec = ModelSpec(effects=check_names([e for e in args.effects.split(",") if e]))
    ids, wheels = zip(*treads.five_treads())
    settings = testbed.TestbedSettings(trials=args.trials)
    out = out_dir(args.out)
    modes = ("steady", "dynamic") if args.mode == "both" else (args.mode,)
    meta = provenance(config={"soil": soil.as_dict(), "soil_name": soil.name, "effects": list(spec.effects),
                              "loads_N": loads, "slips": slips, "grouser_angle_deg": treads.ANGLED_DEG},
                      settings=settings, seed=settings.seed)
    results = {}
    for mode in modes:
        t0 = time.time()
        with Progress(1 if mode == "steady" else settings.chunks, f"five treads ({mode})",
                      enabled=progress_enabled()) as bar:
            ds = testbed.run([soil], [soil.name], list(wheels), list(ids), loads, slips, mode, spec, settings, bar)
        results[mode] = ds
        write_csv(out / f"testbed_{mode}.csv", ds, meta={**meta, "mode": mode, "wall_time_s": time.time() - t0})
    main = results["steady" if "steady" in results else modes[0]]
    # ratios from the nominal soil (no trial scatter): what the model itself predicts for each tread
    nominal = testbed.run([soil], [soil.name], list(wheels), list(ids), loads, slips, "steady", spec,
                          dataclasses.replace(settings, trials=1, variability=0.0))
    write_csv(out / "testbed_nominal.csv", nominal, meta={**meta, "mode": "steady", "variability": 0.0})
    lines = _tread_table(nominal, ids, loads, slips)
    if len(modes) == 2:
        lines += _agreement_table(results["steady"], results["dynamic"])
    (out / "five_treads.md").write_text("\n".join(lines) + "\n")
    for load in loads:
        sel = main.select(main.vertical_load_N == load)
        sums = {i: sel.select(sel.wheel_id == i).summary(load_step=None) for i in ids}
        figures.single_wheel(sums, out / f"five_treads_W{load:g}N.png",
                             title=f"Five treads on {soil.name}, W = {load:g} N ({'+'.join(spec.effects) or 'base'})",
                             meta=meta)
    print("\n".join(lines))
    print(f"wrote {out}")
    return 0


def _means(ds, wheel_id, load):
    sel = ds.select((ds.wheel_id == wheel_id) & (ds.vertical_load_N == load))
    sm = sel.summary(load_step=None)
    order = np.argsort(sm["slip"])
    return np.asarray(sm["slip"])[order], np.asarray(sm["drawbar_pull_N_mean"])[order], \
        np.asarray(sm["sinkage_m_mean"])[order]


def _tread_table(ds, ids, loads, slips):
    lines = ["# Five treads: drawbar-pull ratios and sinkage changes (model, nominal soil)", "",
             "Paper (dry sand, load not stated): 9 grousers about 5x the smooth drawbar pull, 18 about +30 % over 9,",
             "little effect on sinkage, no significant difference among the 18-grouser treads.", ""]
    for load in loads:
        lines += [f"## W = {load:g} N", "",
                  "| slip | DP smooth [N] | DP 9 [N] | DP 18 [N] | DP 9 / smooth | DP 18 / 9 | DP 18 angled / 18 | "
                  "DP 18 semi-sph. / 18 | sinkage smooth [mm] | sinkage 9 vs smooth | sinkage 18 vs 9 |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        s, dp0, h0 = _means(ds, "smooth", load)
        _, dp9, h9 = _means(ds, "g9_straight", load)
        _, dp18, h18 = _means(ds, "g18_straight", load)
        _, dpa, _ = _means(ds, "g18_angled", load)
        _, dps, _ = _means(ds, "g18_semi_spherical", load)
        for i in range(len(s)):
            r1 = dp9[i] / dp0[i] if dp0[i] > 0.05 else float("nan")  # a ratio to DP <= 0 has no meaning
            lines.append(f"| {s[i]:.2f} | {dp0[i]:.2f} | {dp9[i]:.2f} | {dp18[i]:.2f} | "
                         f"{'n/a (smooth DP <= 0)' if np.isnan(r1) else f'{r1:.2f}'} | "
                         f"{'n/a' if dp9[i] <= 0.05 else f'{dp18[i] / dp9[i]:.2f}'} | "
                         f"{dpa[i] / dp18[i]:.2f} | {dps[i] / dp18[i]:.2f} | {h0[i] * 1e3:.1f} | "
                         f"{(h9[i] / h0[i] - 1) * 100:+.1f} % | {(h18[i] / h9[i] - 1) * 100:+.1f} % |")
        lines.append("")
    return lines


def _agreement_table(steady, dynamic):
    lines = ["## Dynamic MJX testbed against the steady-state path (every trial, slips 0.1 to 0.7)", "",
             "| tread | load [N] | slip | DP steady [N] | DP dynamic [N] | rel. diff DP | sinkage steady [mm] | "
             "sinkage dynamic [mm] | rel. diff sinkage |", "|---|---|---|---|---|---|---|---|---|"]
    worst_dp = worst_h = 0.0
    for i in range(len(steady)):
        if not (0.1 - 1e-9 <= steady.slip[i] <= 0.7 + 1e-9):
            continue
        a, b = steady.drawbar_pull_N[i], dynamic.drawbar_pull_N[i]
        ha, hb = steady.sinkage_m[i], dynamic.sinkage_m[i]
        rd = abs(b - a) / max(abs(a), 1e-9)
        rh = abs(hb - ha) / ha
        worst_dp, worst_h = max(worst_dp, rd), max(worst_h, rh)
        if steady.trial[i] == 0:
            lines.append(f"| {steady.wheel_id[i]} | {steady.vertical_load_N[i]:g} | {steady.slip[i]:.2f} | {a:.4f} | "
                         f"{b:.4f} | {rd:.1e} | {ha * 1e3:.4f} | {hb * 1e3:.4f} | {rh:.1e} |")
    lines += ["", f"Largest relative difference over all {len(steady)} trials with 0.1 <= s <= 0.7: "
              f"drawbar pull {worst_dp:.2e}, sinkage {worst_h:.2e} (limit 2e-2). Rows above: trial 0 of each case.", ""]
    return lines


def run_fit_recovery(args: argparse.Namespace) -> int:
    enable_x64(True)
    import jax
    import jax.numpy as jnp

    from rcast_jax.fitting import FitSettings, engine, synthetic
    from rcast_jax.fitting.api import DEFAULT_FREE, _predict
    from rcast_jax.fitting.data import prepare
    from rcast_jax.fitting.models import SteadyModel
    from rcast_jax.fitting.space import Space
    from rcast_jax.io import provenance, write_json
    from rcast_jax.terramechanics import load_soil, make_wheel

    true, init = load_soil(args.truth), load_soil(args.init)
    loads, slips = [20.0, 40.0, 80.0], [0.05, 0.1, 0.2, 0.3, 0.45, 0.6, 0.75]
    datas = [prepare(synthetic.make_dataset(true, [("w", make_wheel(0.1, 0.06))], loads, slips, seed=s))[0]
             for s in range(args.seeds)]
    batch = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *datas)
    space = Space(DEFAULT_FREE)
    u0 = space.from_physical({n: float(init.get(n)) for n in DEFAULT_FREE})
    settings = FitSettings(starts=4, adam_max_chunks=6)
    t0 = time.time()
    u, loss, cov, s2, done = engine.fit_many(SteadyModel(), space, init, batch, u0, settings)
    wall = time.time() - t0
    hits = {n: 0 for n in DEFAULT_FREE}
    rmse = []
    for b in range(args.seeds):
        iv, _ = engine.intervals_from_cov(space, u[b], cov[b])
        for n in DEFAULT_FREE:
            hits[n] += iv[n][0] <= float(true.get(n)) <= iv[n][1]
        y = np.asarray(_predict(SteadyModel(), space, init, datas[b], jnp.asarray(u[b])))
        rmse.append(np.sqrt(np.mean((y - np.asarray(datas[b].meas)) ** 2, axis=0)))
    ratio = (np.mean(rmse, axis=0) / np.asarray(synthetic.DEFAULT_NOISE)).tolist()
    summary = {"seeds": args.seeds, "truth": args.truth, "init": args.init, "free": list(DEFAULT_FREE),
               "inside_95_interval": hits, "rmse_over_noise": dict(zip(("drawbar_pull_N", "torque_Nm", "sinkage_m"),
                                                                       ratio)),
               "reduced_chi2": [float(x) for x in s2], "all_converged": bool(np.all(done)),
               "rows_per_data_set": int(datas[0].radius.shape[0]), "batched_wall_time_s": wall}
    out = out_dir(args.out)
    write_json(out / "synthetic_recovery.json", summary, meta=provenance(settings=settings))
    print(f"synthetic recovery, {args.seeds} seeds in one batch ({wall:.0f} s): inside 95 % intervals {hits}; "
          f"RMSE / noise {np.round(ratio, 3).tolist()}")
    ok = all(h >= 0.85 * args.seeds for h in hits.values()) and all(abs(r - 1) <= 0.2 for r in ratio)
    return 0 if ok else 1
