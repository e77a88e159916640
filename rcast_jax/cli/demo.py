"""``rcast demo``: the main job on built-in defaults; prints a summary and writes plots under results/.

1. step-descent validation of the canonical rover (quasi-static analysis vs dynamic MJX, paper Fig. 5);
2. the paper's five treads on a dry sand (single-wheel testbed, steady-state path);
3. a soil fit to data the demo generates itself (known parameters plus noise): recovered values, intervals;
4. a small batched design run: chassis variants x soils on soft soil in one compiled call.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from rcast_jax.cli import validate
from rcast_jax.cli.common import enable_x64, out_dir


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the built-in demo (validation, testbed, fit, batched design run)")
    p.add_argument("--out", default="results/demo", help="output directory (default results/demo)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    t_all = time.time()
    out = out_dir(args.out)
    lines = []
    # 1. step descent
    ns = argparse.Namespace(chassis="rb_val", step_height=0.30, points=29, float32=False, out=str(out / "step_descent"))
    code = validate.run_step_descent(ns)
    import json
    sd = json.loads((out / "step_descent" / "step_descent.json").read_text())
    lines.append(f"step descent (rb_val, d = 0.30 m): max |mu_dynamic - mu_quasistatic| = "
                 f"{sd['max_abs_mu_difference']:.2e} (limit 0.01)")
    enable_x64(True)
    from rcast_jax.fitting import FitSettings, fit_dataset, synthetic
    from rcast_jax.fitting import report as fit_report
    from rcast_jax.io import provenance
    from rcast_jax.reports import figures
    from rcast_jax.scenarios import mobility, testbed, treads
    from rcast_jax.terramechanics import ModelSpec, load_soil, make_wheel
    from rcast_jax.wheeldata import write_csv

    # 2. five treads
    soil = load_soil("dry_sand")
    ids, wheels = zip(*treads.five_treads())
    ds = testbed.run([soil], ["dry_sand"], list(wheels), list(ids), [30.0], np.linspace(0.05, 0.7, 8), "steady",
                     ModelSpec(effects=("grouser_thrust",)), testbed.TestbedSettings(trials=3))
    (out / "testbed").mkdir(exist_ok=True)
    write_csv(out / "testbed" / "five_treads.csv", ds, meta=provenance())
    figures.single_wheel({i: ds.select(ds.wheel_id == i).summary(load_step=None) for i in ids},
                         out / "testbed" / "five_treads.png", title="Five treads on dry sand, W = 30 N")
    # the summary quotes the nominal soil (no trial scatter), so tread differences are not scatter
    s_q = float(ds.slip[8])
    nom = testbed.run([soil], ["dry_sand"], list(wheels), list(ids), [30.0], [s_q], "steady",
                      ModelSpec(effects=("grouser_thrust",)), testbed.TestbedSettings(trials=1, variability=0.0))
    s03 = {i: float(nom.drawbar_pull_N[nom.wheel_id == i][0]) for i in ids}
    lines.append("five treads, drawbar pull at s = %.2f, nominal soil [N]: " % s_q
                 + ", ".join(f"{k} {v:.2f}" for k, v in s03.items())
                 + " (the plotted trials add 3 % soil scatter per trial)")
    # 3. fit to self-generated data
    true = load_soil("lete_sand")
    data = synthetic.make_dataset(true, [("w", make_wheel(0.1, 0.06))], [20.0, 40.0, 80.0],
                                  [0.05, 0.1, 0.2, 0.3, 0.45, 0.6, 0.75], trials=2, seed=0)
    rep = fit_dataset(data, load_soil("dry_sand"), settings=FitSettings(starts=4))
    (out / "fit").mkdir(exist_ok=True)
    fit_report.write(rep, data, out / "fit", provenance(seed=0), title="fit to demo data (truth: lete_sand)")
    hits = sum(rep.intervals[n][0] <= float(true.get(n)) <= rep.intervals[n][1] for n in rep.free)
    lines.append(f"soil fit to {len(data)} generated trials: {hits}/{len(rep.free)} true values inside the 95 % "
                 f"intervals, reduced chi2 = {rep.reduced_chi2:.2f}")
    # 4. batched design run
    from rcast_jax.chassis import load_chassis
    base = load_chassis("rb_val")
    cfgs = [base.replace(wheel_radius=r) for r in (0.10, 0.125, 0.15)]
    soils = [load_soil("dry_sand"), load_soil("lunar_soil")]
    t0 = time.time()
    res = mobility.batch_flat_drive(cfgs, soils, duration=3.0)[0]
    lines.append(f"batched drive: {len(cfgs)} wheel radii x {len(soils)} soils in one call ({time.time() - t0:.0f} s): "
                 "speed [m/s] " + "; ".join(f"r = {c.wheel_radius:g}: " + ", ".join(f"{v:.3f}" for v in row)
                                            for c, row in zip(cfgs, res["speed_m_s"])))
    summary = "\n".join(["rcast demo summary", *("  " + x for x in lines),
                         f"  total {time.time() - t_all:.0f} s; results in {out}"])
    Path(out / "summary.txt").write_text(summary + "\n")
    print(summary)
    return code
