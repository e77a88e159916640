"""Ranking reports of a sweep: ranked table, Pareto fronts, ranking across soils, top designs' configs and runs.

Ranking: designs (variants) are scored per objective averaged over soils (objectives from the sweep file,
``COLUMN:max|min``); the rank is the Pareto layer (non-dominated sorting, Deb et al. 2002), ties broken by
the first objective. Rank agreement between soils: Spearman correlation of the per-soil rankings of the
first soil-dependent objective.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rcast_jax.reports import html as html_lib
from rcast_jax.reports.figures import _plt, save


def load_results(sweep_dir):
    import pyarrow.parquet as pq
    d = Path(sweep_dir)
    path = d / "results.parquet"
    if not path.exists():
        from rcast_jax.core.errors import ConfigError
        raise ConfigError(d, None, "has no results.parquet (the sweep is not complete; run it again to resume)",
                          "a finished sweep directory")
    table = pq.read_table(path).to_pydict()
    manifest = json.loads((d / "manifest.json").read_text())
    return {k: np.asarray(v) for k, v in table.items()}, manifest


def pareto_layers(obj: np.ndarray) -> np.ndarray:
    """Layer index (0 = non-dominated) of each row of ``obj`` (all objectives to be maximised; NaN worst)."""
    x = np.where(np.isnan(obj), -np.inf, obj)
    n = len(x)
    layer = np.full(n, -1)
    remaining = np.arange(n)
    k = 0
    while len(remaining):
        sub = x[remaining]
        dominated = np.zeros(len(sub), bool)
        for i in range(len(sub)):
            better_eq = np.all(sub >= sub[i], axis=1)
            strictly = np.any(sub > sub[i], axis=1)
            dominated[i] = np.any(better_eq & strictly)
        front = remaining[~dominated]
        layer[front] = k
        remaining = remaining[dominated]
        k += 1
    return layer


def _spearman(a, b):
    ok = ~(np.isnan(a) | np.isnan(b))
    if ok.sum() < 3:
        return float("nan")
    ra = np.argsort(np.argsort(a[ok]))
    rb = np.argsort(np.argsort(b[ok]))
    return float(np.corrcoef(ra, rb)[0, 1])


def rank_designs(table, objectives):
    ids = np.unique(table["variant_id"])
    cols = []
    for col, sense in objectives:
        vals = np.array([np.nanmean(np.where(table["variant_id"] == i, table[col].astype(float), np.nan))
                         if np.any((table["variant_id"] == i) & ~np.isnan(table[col].astype(float))) else np.nan
                         for i in ids])
        cols.append(vals if sense == "max" else -vals)
    obj = np.stack(cols, axis=1)
    layer = pareto_layers(obj)
    order = np.lexsort((-np.nan_to_num(obj[:, 0], nan=-np.inf), layer))
    return ids[order], layer[order], obj[order] * np.array([1 if s == "max" else -1 for _, s in objectives])


def write_report(sweep_dir, out, top: int = 10):
    table, manifest = load_results(sweep_dir)
    spec = manifest["sweep"]
    objectives = [tuple(o) for o in spec["objectives"]]
    params = [p[0] for p in spec["parameters"]]
    valid = table["valid"].astype(bool)
    t = {k: v[valid] for k, v in table.items()}
    ids, layer, objv = rank_designs(t, objectives)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meta = manifest.get("provenance")
    figs = [_pareto_figure(objv, layer, objectives, out / "pareto.png", meta)]
    soils = list(dict.fromkeys(t["soil"]))
    soil_obj = next(((c, s) for c, s in objectives if c.split(".")[0] not in ("step_climb", "tipover", "mass_kg")
                     and c != "mass_kg"), None)
    soil_rows, corr_rows = [], []
    if soil_obj and len(soils) > 1:
        col, sense = soil_obj
        per = {}
        for s in soils:
            m = t["soil"] == s
            v = np.array([np.nanmean(t[col][m & (t["variant_id"] == i)].astype(float)) for i in ids])
            per[s] = v if sense == "max" else -v
        for i, a in enumerate(soils):
            for b in soils[i + 1:]:
                corr_rows.append([a, b, _spearman(per[a], per[b])])
        for s in soils:
            best = ids[np.argsort(-np.nan_to_num(per[s], nan=-np.inf))[:5]]
            soil_rows.append([s] + [int(b) for b in best])
        figs.append(_soil_figure(per, soils, col, out / "soils.png", meta))
    header = ["rank", "variant", "Pareto layer"] + [f"{c} ({s})" for c, s in objectives] + params
    rows = []
    first = {int(i): np.flatnonzero(t["variant_id"] == i)[0] for i in ids[:max(top, 20)]}
    for r, (i, lay, o) in enumerate(zip(ids[:20], layer[:20], objv[:20]), start=1):
        j = first[int(i)]
        rows.append([r, int(i), int(lay)] + [float(x) for x in o] + [float(t[p][j]) for p in params])
    n_invalid = int((~table["valid"].astype(bool)).sum() / max(len(soils), 1))
    flags = {c: int(np.sum(table[c].astype(str) != "")) for c in table if c.endswith(".flag")}
    blocks = [("h1", f"Ranking report: {spec['name']}"),
              ("p", f"{spec['samples']} variants of {spec['chassis']} ({spec['sampling']} sampling, seed {spec['seed']}) "
                    f"x {len(soils)} soils ({', '.join(soils)}) through {', '.join(spec['scenarios'])}. Invalid "
                    f"geometries: {n_invalid}. Diverged runs per scenario (flagged, excluded): {flags}."),
              ("p", "Objectives (averaged over soils): " + ", ".join(f"{c} ({s})" for c, s in objectives)
               + ". Rank = Pareto layer, then the first objective."),
              ("h2", "Ranked designs (top 20)"), ("table", (header, rows)),
              ("h2", "Pareto fronts"), ("img", figs[0])]
    if soil_rows:
        blocks += [("h2", f"Ranking across soils ({soil_obj[0]})"),
                   ("table", (["soil", "best", "2nd", "3rd", "4th", "5th"], soil_rows)),
                   ("table", (["soil A", "soil B", "Spearman rank correlation"], corr_rows)),
                   ("img", figs[1])]
    blocks += [("h2", f"Top {top} designs: full configurations")]
    for i in ids[:top]:
        blocks.append(("pre", _variant_toml(spec, table, int(i))))
    runs = _top_runs(spec, table, ids[: min(3, len(ids))], out, meta)
    if runs:
        blocks += [("h2", "Runs of the top designs (flat drive on the first soil)"), ("img", runs)]
    h, m = html_lib.write(out, "report", f"rcast ranking: {spec['name']}", blocks)
    return [h, m]


def _variant_toml(spec, table, vid: int) -> str:
    from rcast_jax.chassis import load_chassis
    from rcast_jax.design.sweepfile import apply
    cfg = load_chassis(spec["chassis"])
    j = np.flatnonzero(table["variant_id"] == vid)[0]
    var = apply(cfg, [tuple(p) for p in spec["parameters"]], [float(table[p[0]][j]) for p in spec["parameters"]])
    lines = [f"# variant {vid} of sweep {spec['name']} (base {spec['chassis']})"]
    for k, v in var.__dict__.items():
        if k in ("source",):
            continue
        lines.append(f"{k} = {json.dumps(v) if not isinstance(v, tuple) else json.dumps(list(v))}")
    return "\n".join(lines)


def _pareto_figure(objv, layer, objectives, path, meta):
    plt = _plt()
    k = len(objectives)
    pairs = [(0, j) for j in range(1, k)] or [(0, 0)]
    fig, axes = plt.subplots(1, len(pairs), figsize=(4.6 * len(pairs), 3.8), squeeze=False)
    for ax, (a, b) in zip(axes[0], pairs):
        front = layer == 0
        ax.scatter(objv[~front, b], objv[~front, a], s=8, c="0.7", label="dominated")
        ax.scatter(objv[front, b], objv[front, a], s=18, c="tab:red", label="Pareto front (layer 0)")
        ax.set_xlabel(objectives[b][0])
        ax.set_ylabel(objectives[a][0])
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    return save(fig, path, meta)


def _soil_figure(per, soils, col, path, meta):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.8))
    ref = per[soils[0]]
    order = np.argsort(-np.nan_to_num(ref, nan=-np.inf))
    for s in soils:
        ax.plot(np.arange(len(order)), per[s][order], ".", ms=3, label=s)
    ax.set_xlabel(f"designs sorted by {soils[0]}")
    ax.set_ylabel(col)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, path, meta)


def _top_runs(spec, table, ids, out, meta):
    """Re-run the flat drive of the top designs (single runs with traces) on the first soil."""
    if "flat_drive" not in spec["scenarios"] or not spec["soils"]:
        return None
    from rcast_jax.chassis import load_chassis
    from rcast_jax.design.sweepfile import apply
    from rcast_jax.scenarios import registry
    from rcast_jax.terramechanics import load_soil
    plt = _plt()
    base = load_chassis(spec["chassis"])
    soil = load_soil(spec["soils"][0])
    sc = registry.get("flat_drive")
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for vid in ids:
        j = np.flatnonzero(table["variant_id"] == vid)[0]
        cfg = apply(base, [tuple(p) for p in spec["parameters"]], [float(table[p[0]][j]) for p in spec["parameters"]])
        p = dict(spec["scenario_params"].get("flat_drive", {}))
        res = sc.run(cfg, soil, p)
        s = res.series
        axes[0].plot(s["t"], s["x_m"], label=f"variant {vid}")
        axes[1].plot(s["t"], np.mean(s["sinkage_m"], axis=1) * 1e3)
        axes[2].plot(s["t"], s["pitch_deg"])
    for ax, yl in zip(axes, ("x [m]", "mean sinkage [mm]", "pitch [deg]")):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return save(fig, out / "top_runs.png", meta)
