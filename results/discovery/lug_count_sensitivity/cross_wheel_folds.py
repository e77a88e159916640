"""Cross-wheel folds, outside the discovery: fit a fixed model on one wheel (fit_dataset, 8 starts; a lug effect's
parameters held at their theory defaults when the training wheel is smooth, as the discovery's fold_start does),
predict the other wheel, print per-level standardised residuals and a gap-like pooled RMS.

    CW_CSV=results/_scratch/cmu_both.csv .venv/bin/python results/discovery/lug_count_sensitivity/cross_wheel_folds.py \
        rim_interface,rear_region,slip_sinkage,lug_excavation \
        rim_friction_deficit=0.46,rim_adhesion_deficit=1,rim_mobilisation_deficit=0.9

(results/_scratch is git-ignored: make the CSVs with `rcast data convert cmu`, README of results/discovery.)"""
import json, sys, numpy as np, jax
jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp
from rcast_jax.wheeldata import read_csv
from rcast_jax.fitting.api import fit_dataset, _predict
from rcast_jax.fitting.data import prepare
from rcast_jax.fitting.models import SteadyModel
from rcast_jax.fitting.space import Space
from rcast_jax.fitting import engine
from rcast_jax.terramechanics import ModelSpec, load_soil

effects = sys.argv[1].split(",")
hold = dict(kv.split("=") for kv in sys.argv[2].split(",")) if len(sys.argv) > 2 and sys.argv[2] else {}
hold = {k: float(v) for k, v in hold.items()}
init = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
import os
ds = read_csv(os.environ.get("CW_CSV", "results/_scratch/cmu_both.csv"))
soil0 = load_soil("cmu_sand").set(**{k: jnp.asarray(v) for k, v in {**hold, **init}.items()})
fd_all, lv_all, _ = prepare(ds)
scale = np.asarray(fd_all.scale)
tot = []
for train_w, test_w in [("cmu_k10_smooth", "cmu_k10_grouser"), ("cmu_k10_grouser", "cmu_k10_smooth")]:
    tr = ds.select(ds.wheel_id == train_w); te = ds.select(ds.wheel_id == test_w)
    h = dict(hold)
    if train_w.endswith("smooth"):
        for e in effects:
            from rcast_jax.terramechanics import effects as E
            if E.get(e).uses_lugs or e == "lug_excavation":
                for p in E.get(e).params: h[p.name] = p.default
    rep = fit_dataset(tr, soil0.set(**{k: jnp.asarray(v) for k, v in h.items()}), effects=effects, hold=h, settings=engine.FitSettings(starts=8))
    spec = ModelSpec(effects=tuple(effects))
    fd, lv, _ = prepare(te)
    names = tuple(rep.free)
    space = Space(names)
    u = space.from_physical({n: rep.params[n] for n in names})
    y = np.asarray(_predict(SteadyModel(spec), space, rep.soil, fd, jnp.asarray(u)))
    meas = np.stack([te.drawbar_pull_N, te.torque_Nm, te.sinkage_m], 1)
    z = (y - meas) / scale
    print(f"train {train_w} chi2red {rep.reduced_chi2:.2f} params", {k: round(rep.params[k], 4) for k in names})
    for li in range(len(lv)):
        sel = lv.index == li
        zz = z[sel]
        tot.append(np.nanmean(np.nan_to_num(zz[:, [0, 2]], nan=0) ** 2, axis=0))
        print(f"  {test_w[8:]} W {lv.load[li]:5.1f} s {lv.slip[li]:+.2f}  DP z {np.mean(zz[:,0]):+6.2f}  sink z {np.mean(zz[:,2]):+6.2f}"
              f"  (sink model {1e3*np.mean(y[sel,2]):5.1f} mm data {1e3*np.mean(meas[sel,2]):5.1f})")
tot = np.array(tot)
print("gap-like RMS: DP %.2f sink %.2f pooled %.2f" % (np.sqrt(tot[:, 0].mean()), np.sqrt(tot[:, 1].mean()), np.sqrt(tot.mean())))
