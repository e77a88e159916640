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
    table = pq.read_table(path)
    manifest = json.loads((d / "manifest.json").read_text())
    return {k: table.column(k).to_numpy() for k in table.column_names}, manifest


def _dominated_by(cand: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """For each row of ``pts``: is it dominated by some row of ``cand``? (maximised objectives; a loop over
    the few objectives, (len(pts), len(cand)) comparisons each)"""
    if len(cand) == 0 or len(pts) == 0:
        return np.zeros(len(pts), bool)
    ge = np.ones((len(pts), len(cand)), bool)
    gt = np.zeros((len(pts), len(cand)), bool)
    for j in range(pts.shape[1]):
        c, q = cand[None, :, j], pts[:, j, None]
        ge &= c >= q
        gt |= c > q
    return np.any(ge & gt, axis=1)


def _front(x: np.ndarray, block: int = 512) -> np.ndarray:
    """Non-dominated mask of the rows of ``x`` (maximised; no NaN). Rows in descending lexicographic order
    cannot be dominated by a later row, so each block of them is checked against the front found so far,
    and its survivors against each other (a dominated row's dominator is dominated by a front row:
    transitivity)."""
    n = len(x)
    order = np.lexsort(tuple(-x[:, j] for j in range(x.shape[1] - 1, -1, -1)))
    xs = x[order]
    keep = np.zeros(n, bool)
    front = xs[:0]
    for b0 in range(0, n, block):
        blk = xs[b0:b0 + block]
        alive = np.flatnonzero(~_dominated_by(front, blk))
        sub = blk[alive]
        nd = alive[~_dominated_by(sub, sub)]
        keep[b0 + nd] = True
        front = np.concatenate([front, blk[nd]])
    out = np.zeros(n, bool)
    out[order] = keep
    return out


def pareto_layers(obj: np.ndarray, min_ranked: int | None = None) -> np.ndarray:
    """Layer index (0 = non-dominated) of each row of ``obj`` (all objectives to be maximised; NaN worst).

    ``min_ranked``: stop peeling layers once at least this many rows have a layer; the rest get the next
    layer index L (meaning: layer L or worse). Non-dominated sorting after Deb et al. (2002)."""
    x = np.where(np.isnan(obj), -np.inf, np.asarray(obj, dtype=float))
    n = len(x)
    layer = np.full(n, -1)
    remaining = np.arange(n)
    k = 0
    while len(remaining):
        if min_ranked is not None and n - len(remaining) >= min_ranked:
            layer[remaining] = k
            break
        f = _front(x[remaining])
        layer[remaining[f]] = k
        remaining = remaining[~f]
        k += 1
    return layer


def _spearman(a, b):
    ok = ~(np.isnan(a) | np.isnan(b))
    if ok.sum() < 3:
        return float("nan")
    ra = np.argsort(np.argsort(a[ok]))
    rb = np.argsort(np.argsort(b[ok]))
    return float(np.corrcoef(ra, rb)[0, 1])


def _group_mean(inv: np.ndarray, n: int, values) -> np.ndarray:
    """nanmean of ``values`` per group ``inv`` (NaN where a group has no finite value)."""
    v = np.asarray(values, dtype=float)
    ok = ~np.isnan(v)
    cnt = np.bincount(inv, weights=ok, minlength=n)
    tot = np.bincount(inv, weights=np.where(ok, v, 0.0), minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan)


def rank_designs(table, objectives, min_ranked: int | None = None):
    """(ids, Pareto layers, objective values) of the designs, best first: objectives averaged over soils,
    ranked by Pareto layer, then the first objective."""
    ids, inv = np.unique(table["variant_id"], return_inverse=True)
    cols = []
    for col, sense in objectives:
        vals = _group_mean(inv, len(ids), table[col])
        cols.append(vals if sense == "max" else -vals)
    obj = np.stack(cols, axis=1)
    layer = pareto_layers(obj, min_ranked)
    order = np.lexsort((-np.nan_to_num(obj[:, 0], nan=-np.inf), layer))
    return ids[order], layer[order], obj[order] * np.array([1 if s == "max" else -1 for _, s in objectives])


def _timing(sweep_dir: Path) -> str:
    files = sorted(Path(sweep_dir).glob("timing*.json"))
    if not files:
        return ""
    runs = [r for f in files for r in json.loads(f.read_text())["runs"]]
    wall = sum(r["wall_s"] for r in runs)
    n = sum(len(r["shards"]) for r in runs)
    devs = sorted({f"{r['device']} x {r['device_count']}" for r in runs})
    return f" Simulation wall time {wall:.1f} s over {n} shards in {len(runs)} run(s) on {', '.join(devs)}."


def write_report(sweep_dir, out, top: int = 10):
    table, manifest = load_results(sweep_dir)
    spec = manifest["sweep"]
    objectives = [tuple(o) for o in spec["objectives"]]
    params = [p[0] for p in spec["parameters"]]
    valid = table["valid"].astype(bool)
    t = {k: v[valid] for k, v in table.items()}
    n_designs = len(np.unique(t["variant_id"]))
    full = n_designs <= 20000  # every layer for moderate sweeps; the leading layers only beyond
    ids, layer, objv = rank_designs(t, objectives, None if full else max(top, 20, 1000))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    meta = manifest.get("provenance")
    figs = [_pareto_figure(objv, layer, objectives, out / "pareto.png", meta)]
    soils = list(dict.fromkeys(t["soil"]))
    from rcast_jax.scenarios.arrays import SOIL_SCENARIOS
    soil_obj = next(((c, s) for c, s in objectives if c.split(".")[0] in SOIL_SCENARIOS), None)
    soil_rows, corr_rows = [], []
    if soil_obj and len(soils) > 1:
        col, sense = soil_obj
        uid, inv_all = np.unique(t["variant_id"], return_inverse=True)
        per = {}
        for s in soils:  # a handful of soils: a loop over soils, not over designs
            m = t["soil"] == s
            v = _group_mean(inv_all[m], len(uid), np.asarray(t[col])[m].astype(float))
            v = v[np.searchsorted(uid, ids)]  # in ranked order
            per[s] = v if sense == "max" else -v
        for i, a in enumerate(soils):
            for b in soils[i + 1:]:
                corr_rows.append([a, b, _spearman(per[a], per[b])])
        for s in soils:
            best = ids[np.argsort(-np.nan_to_num(per[s], nan=-np.inf), kind="stable")[:5]]
            soil_rows.append([s] + [int(b) for b in best])
        figs.append(_soil_figure(per, soils, col, out / "soils.png", meta))
    cap_col = "step_climb.reached_cap" if "step_climb.reached_cap" in t else None
    header = ["rank", "variant", "Pareto layer"] + [f"{c} ({s})" for c, s in objectives] + params
    if cap_col:
        header.append("step climb at the cap")
    rows = []
    uid_all, first_idx = np.unique(t["variant_id"], return_index=True)
    for r, (i, lay, o) in enumerate(zip(ids[:20], layer[:20], objv[:20]), start=1):
        j = first_idx[np.searchsorted(uid_all, i)]
        lay_txt = int(lay) if full or lay < layer.max() else f">= {int(lay)}"
        row = [r, int(i), lay_txt] + [float(x) for x in o] + [float(t[p][j]) for p in params]
        if cap_col:
            row.append("yes (capability >= the value shown)" if t[cap_col][j] > 0.5 else "no")
        rows.append(row)
    n_invalid = int((~table["valid"].astype(bool)).sum() / max(len(soils), 1))
    flags = {c: int(np.sum(np.asarray(table[c]).astype(str) != "")) for c in table if c.endswith(".flag")}
    blocks = [("h1", f"Ranking report: {spec['name']}"),
              ("p", f"{spec['samples']} variants of {spec['chassis']} ({spec['sampling']} sampling, seed {spec['seed']}) "
                    f"x {len(soils)} soils ({', '.join(soils)}) through {', '.join(spec['scenarios'])}. Invalid "
                    f"geometries: {n_invalid}. Diverged runs per scenario (flagged, excluded): {flags}."
                    + _timing(sweep_dir)),
              ("p", "Objectives (averaged over soils): " + ", ".join(f"{c} ({s})" for c, s in objectives)
               + ". Rank = Pareto layer, then the first objective."
               + ("" if full else f" {n_designs} designs: Pareto layers are peeled until at least "
                  f"{max(top, 20, 1000)} designs are ranked; the rest share the last layer index ('>=').")),
              ]
    if cap_col:
        sc = spec["scenario_params"].get("step_climb", {})
        inv = np.unique(t["variant_id"], return_inverse=True)[1]
        n_cap = int(np.sum(_group_mean(inv, n_designs, t[cap_col]) > 0.5))
        blocks.append(("p", f"Step climb: heights up to {sc.get('max_height_over_diameter', '?')} wheel diameters, "
                            f"refined by bisection to {sc.get('resolution_over_diameter', 0)} diameters. {n_cap} of "
                            f"{n_designs} designs climbed the highest step tried (the cap of the range): their "
                            "capability is at least the value shown, and they tie there."))
    blocks += [("h2", "Ranked designs (top 20)"), ("table", (header, rows)),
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
    """The chassis TOML of a variant (reads back to the same config with any command's chassis argument)."""
    from rcast_jax.chassis import load_chassis
    from rcast_jax.chassis.tomlio import config_toml
    from rcast_jax.design.sweepfile import apply
    cfg = load_chassis(spec["chassis"])
    j = np.flatnonzero(table["variant_id"] == vid)[0]
    var = apply(cfg, [tuple(p) for p in spec["parameters"]], [float(table[p[0]][j]) for p in spec["parameters"]])
    return config_toml(var.replace(name=f"{spec['name']}_v{vid}"),
                       f"variant {vid} of sweep {spec['name']} (base {spec['chassis']}); SI units")


def _pareto_figure(objv, layer, objectives, path, meta):
    plt = _plt()
    k = len(objectives)
    pairs = [(0, j) for j in range(1, k)] or [(0, 0)]
    fig, axes = plt.subplots(1, len(pairs), figsize=(4.6 * len(pairs), 3.8), squeeze=False)
    front = layer == 0
    dom = np.flatnonzero(~front)
    if len(dom) > 50000:  # plot a seeded sample of the dominated designs (all of the front)
        dom = np.sort(np.random.default_rng(0).choice(dom, 50000, replace=False))
    for ax, (a, b) in zip(axes[0], pairs):
        ax.scatter(objv[dom, b], objv[dom, a], s=4 if len(dom) > 5000 else 8, c="0.7",
                   label="dominated" + (" (50,000 of them)" if len(dom) == 50000 else ""))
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
    x = np.arange(len(order))
    if len(order) > 20000:  # a seeded sample of 20,000 designs, still sorted by the first soil
        keep = np.sort(np.random.default_rng(0).choice(len(order), 20000, replace=False))
        x, order = x[keep], order[keep]
    for s in soils:
        ax.plot(x, per[s][order], ".", ms=2 if len(order) > 2000 else 3, label=s)
    ax.set_xlabel(f"designs sorted by {soils[0]}")
    ax.set_ylabel(col)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, path, meta)


def _top_runs(spec, table, ids, out, meta):
    """Re-run the flat drive of the top designs (their config objects, traces) on the first soil: one batched,
    compiled call for all of them (the sweep's base structure)."""
    if "flat_drive" not in spec["scenarios"] or not spec["soils"]:
        return None
    from rcast_jax.chassis import load_chassis
    from rcast_jax.design.sweepfile import apply
    from rcast_jax.scenarios import mobility, registry
    from rcast_jax.scenarios.conditions import drive_settings
    from rcast_jax.terramechanics import load_soil
    plt = _plt()
    base = load_chassis(spec["chassis"])
    soil = load_soil(spec["soils"][0])
    p = registry.get("flat_drive").validate(dict(spec["scenario_params"].get("flat_drive", {})))
    every = 20
    settings = drive_settings("flat_drive", p, record_every=every)
    cfgs = []
    for vid in ids:
        j = np.flatnonzero(table["variant_id"] == vid)[0]
        cfgs.append(apply(base, [tuple(q) for q in spec["parameters"]], [float(table[q[0]][j]) for q in spec["parameters"]]))
    _, traces, _, _ = mobility.batch_flat_drive(cfgs, [soil], settings=settings, base=base)
    tr = {k: np.asarray(v) for k, v in traces.items()}
    t = (np.arange(tr["x"].shape[1]) + 1) * every * settings.dt
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for i, vid in enumerate(ids):
        axes[0].plot(t, tr["x"][i], label=f"variant {vid}")
        axes[1].plot(t, np.mean(tr["sinkage_m"][i], axis=1) * 1e3)
        axes[2].plot(t, np.degrees(tr["pitch"][i]))
    for ax, yl in zip(axes, ("x [m]", "mean sinkage [mm]", "pitch [deg]")):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return save(fig, out / "top_runs.png", meta)
