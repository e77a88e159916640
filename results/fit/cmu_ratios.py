"""Grousered / smooth drawbar-pull ratios and per-level 95 % interval hits of fitted soils on the CMU data.

    .venv/bin/python results/fit/cmu_ratios.py results/fit/cmu_both_rim results/fit/cmu_both_norim ...
    .venv/bin/python results/fit/cmu_ratios.py DIR:rim_friction_deficit=0.46    # a parameter changed after the fit
                                                                                # (a sensitivity, not a fit):
                                                                                # written to DIR/ratios_<KEY>_<VALUE>.json

For each fit directory (``fit.json`` of ``rcast fit-soil``): its soil and effects are rebuilt, the steady
state is evaluated at every measured slip level of the CMU smooth and grousered wheels (at the level's mean
measured load, beta = 0), and written to ``DIR/ratios.json``:

* the model's grousered / smooth drawbar-pull ratio at slip 0.23, 0.50, 0.75, 0.90 beside the measured
  ratio (means of the trials);
* per wheel and quantity (drawbar pull, sinkage), the fraction of slip levels where the model is inside the
  level's 95 % interval of the mean (Student t, >= 2 trials), as in ``rcast fit-soil``'s ``inside_ci_fraction``,
  over the slip levels the fit used (its ``--min-slip``).

The measured data are the CSVs of results/fit/README.md (``results/_scratch/cmu_{smooth,grouser}.csv``).
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from rcast_jax.fitting.data import slip_levels  # noqa: E402
from rcast_jax.terramechanics import ModelSpec, load_soil, make_wheel, steady_state  # noqa: E402
from rcast_jax.wheeldata import read_csv, t_quantile_975  # noqa: E402

DATA = {"smooth": "results/_scratch/cmu_smooth.csv",
        # another lug count's conversion: CMU_GROUSER_CSV=results/_scratch/cmu_grouser_n23.csv
        "grouser": os.environ.get("CMU_GROUSER_CSV", "results/_scratch/cmu_grouser.csv")}
RATIO_SLIPS = (0.23, 0.50, 0.75, 0.90)


def levels(ds):
    """Slip levels as the fits group them (rcast_jax.fitting.data.slip_levels) -> row indices."""
    lv = slip_levels(ds)
    return {float(lv.slip[i]): np.flatnonzero(lv.index == i) for i in range(len(lv))}


def main(dirs):
    data = {w: read_csv(p) for w, p in DATA.items()}
    for arg in dirs:
        d, _, override = arg.partition(":")
        d = Path(d)
        rep = json.loads((d / "fit.json").read_text())
        base = load_soil(rep["provenance"]["config"]["soil_init"])
        soil = base.set(**{k: v for k, v in rep["params"].items() if k in base.parameter_names()})
        name = "ratios.json"
        if override:
            key, _, value = override.partition("=")
            soil = soil.set(**{key: float(value)})
            name = f"ratios_{key}_{value}.json"
        spec = ModelSpec(effects=tuple(rep["effects"]))
        out = {"fit": str(d), "override": override or None, "effects": rep["effects"], "levels": {}, "inside_ci_fraction": {}, "ratios": []}
        pred_dp = {}
        min_slip = rep["provenance"]["config"].get("min_slip")
        out["min_slip"] = min_slip  # the levels scored are the fit's own (--min-slip); the ratios are at driving slips
        for w, ds in data.items():
            if min_slip is not None:
                ds = ds.select(ds.slip >= min_slip)
            wheel = make_wheel(float(ds.radius_m[0]), float(ds.width_m[0]), float(ds.grouser_count[0]),
                               float(ds.grouser_height_m[0]))
            # the model at each trial's own measured load and slip (as the fit), averaged over the level
            per_trial = jax.jit(jax.vmap(lambda w_, s_: steady_state(soil, wheel, w_, s_, spec=spec)))(
                jax.numpy.asarray(ds.vertical_load_N), jax.numpy.asarray(ds.slip))
            hits = {"drawbar_pull_N": [], "sinkage_m": []}
            rows = []
            for s, idx in levels(ds).items():
                load = float(np.mean(ds.vertical_load_N[idx]))
                model = {"drawbar_pull_N": float(np.mean(np.asarray(per_trial.drawbar_pull)[idx])),
                         "sinkage_m": float(np.mean(np.asarray(per_trial.sinkage)[idx]))}
                pred_dp[(w, s)] = model["drawbar_pull_N"]
                row = {"slip": s, "load_N": load, "trials": len(idx)}
                for q in hits:
                    x = getattr(ds, q)[idx]
                    x = x[~np.isnan(x)]
                    row[q] = {"model": model[q], "mean": float(np.mean(x))}
                    if len(x) >= 2:
                        half = t_quantile_975(len(x) - 1) * np.std(x, ddof=1) / np.sqrt(len(x))
                        row[q]["ci95_half"] = float(half)
                        row[q]["inside"] = bool(abs(model[q] - np.mean(x)) <= half)
                        hits[q].append(row[q]["inside"])
                rows.append(row)
            out["levels"][w] = rows
            out["inside_ci_fraction"][w] = {q: (float(np.mean(v)) if v else None) for q, v in hits.items()}
        for s in RATIO_SLIPS:
            m = {w: float(np.mean(ds.drawbar_pull_N[np.abs(ds.slip - s) < 0.03])) for w, ds in data.items()}
            ks = {w: min((k for k in pred_dp if k[0] == w), key=lambda k: abs(k[1] - s)) for w in data}
            mod = {w: pred_dp[ks[w]] for w in data}
            out["ratios"].append({"slip": s, "measured": m["grouser"] / m["smooth"],
                                  "model": mod["grouser"] / mod["smooth"], "model_dp": mod, "measured_dp": m})
        (d / name).write_text(json.dumps(out, indent=1))
        print(arg, "inside 95 % CI:", out["inside_ci_fraction"])
        for r in out["ratios"]:
            print(f"  slip {r['slip']:.2f}: grouser/smooth DP measured {r['measured']:.2f}x, model {r['model']:.2f}x "
                  f"(model DP smooth {r['model_dp']['smooth']:.2f} N, grouser {r['model_dp']['grouser']:.2f} N)")


if __name__ == "__main__":
    main(sys.argv[1:])
