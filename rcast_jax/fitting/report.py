"""fit.json and fit.png of a soil fit."""
from __future__ import annotations

import functools
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from rcast_jax.fitting.api import FitReport
from rcast_jax.io import write_json
from rcast_jax.terramechanics import ModelSpec, Wheel, steady_state
from rcast_jax.wheeldata import WheelDataset


@functools.lru_cache(maxsize=16)
def _curve_program(spec: ModelSpec):
    """Steady state over a slip grid, jitted once per model spec (soil, wheel and load are arguments)."""
    return jax.jit(jax.vmap(lambda soil, wheel, load, s: steady_state(soil, wheel, load, s, 0.0, spec),
                            in_axes=(None, None, None, 0)))


def model_curves(report: FitReport, ds: WheelDataset, n: int = 41) -> dict:
    """Steady-state curves of the fitted soil on a dense slip grid, per wheel and load group."""
    from rcast_jax.fitting.data import slip_levels
    levels = slip_levels(ds)
    spec = ModelSpec(effects=tuple(report.effects))
    curves = {}
    for g in sorted(set(levels.group_of)):
        li = np.flatnonzero(levels.group_of == g)
        rows = np.flatnonzero(np.isin(levels.index, li))
        i0 = rows[0]
        load = float(np.mean(ds.vertical_load_N[rows]))
        lo, hi = float(ds.slip[rows].min()), float(ds.slip[rows].max())
        slips = np.linspace(lo, min(hi, 0.999), n)
        gc = ds.grouser_count[i0]
        wheel = Wheel(radius=jnp.asarray(ds.radius_m[i0]), width=jnp.asarray(ds.width_m[i0]),
                      grouser_count=jnp.asarray(0.0 if np.isnan(gc) else gc),
                      grouser_height=jnp.asarray(np.nan_to_num(ds.grouser_height_m[i0])))
        f = _curve_program(spec)(report.soil, wheel, jnp.asarray(load), jnp.asarray(slips))
        curves[f"{ds.wheel_id[i0]}, W = {load:.3g} N"] = {"slip": slips, "drawbar_pull_N": np.asarray(f.drawbar_pull),
                                                           "torque_Nm": np.asarray(f.torque),
                                                           "sinkage_m": np.asarray(f.sinkage)}
    return curves


def write(report: FitReport, ds: WheelDataset, out: Path, meta: dict, title: str = "") -> None:
    from rcast_jax.fitting.data import slip_levels
    from rcast_jax.reports import figures
    out = Path(out)
    write_json(out / "fit.json", report.to_json(), meta=meta)
    levels = slip_levels(ds)
    sums = {}
    for g in sorted(set(levels.group_of)):
        li = np.flatnonzero(levels.group_of == g)
        rows = np.flatnonzero(np.isin(levels.index, li))
        sel = ds.select(rows)
        label = f"{ds.wheel_id[rows[0]]}, W = {np.mean(ds.vertical_load_N[rows]):.3g} N"
        sums[label] = _summary_by_levels(sel, levels.index[rows])
    figures.single_wheel(sums, out / "fit.png", title=title, meta=meta, curves=model_curves(report, ds))


def _summary_by_levels(ds: WheelDataset, idx) -> dict:
    """summary() keyed by our fitting slip levels (mean slip of each level)."""
    from rcast_jax.wheeldata import MEASURED_COLUMNS, t_quantile_975
    out = {"slip": []}
    for q in MEASURED_COLUMNS:
        out[f"{q}_mean"], out[f"{q}_ci95"] = [], []
    for li in sorted(set(idx)):
        rows = np.flatnonzero(idx == li)
        out["slip"].append(float(np.mean(ds.slip[rows])))
        for q in MEASURED_COLUMNS:
            v = getattr(ds, q)[rows]
            v = v[~np.isnan(v)]
            out[f"{q}_mean"].append(float(np.mean(v)) if len(v) else np.nan)
            out[f"{q}_ci95"].append(t_quantile_975(len(v) - 1) * float(np.std(v, ddof=1)) / np.sqrt(len(v))
                                    if len(v) >= 2 else np.nan)
    return {k: np.asarray(v) for k, v in out.items()}
