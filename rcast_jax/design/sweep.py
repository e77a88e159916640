"""Sweep jobs: chassis variants x soils through scenarios, in fixed-shape shards, written to Parquet,
resumable (a killed run restarted finishes with every row exactly once).

Layout of an output directory::

    manifest.json          sweep spec, config hash, seed, package versions, device, shard count
    shards/shard_00000.parquet ...   one file per shard, written atomically (temporary name, then rename)
    results.parquet        all rows (rebuilt from the shards at the end)

Rows: one per (variant, soil) with the sampled parameters, total mass, validity (variants whose geometry
is impossible are kept with the reason and no metrics), and ``<scenario>.<metric>`` columns with a
``<scenario>.flag`` column (the divergence reason, empty when fine).
"""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np

from rcast_jax.core.errors import ConfigError
from rcast_jax.design import sampling
from rcast_jax.design.sweepfile import SweepSpec, apply


def _pa():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:  # pragma: no cover
        raise RuntimeError("sweeps write Parquet: pip install 'rcast-jax[sweep]' (pyarrow)") from exc
    return pa, pq


def unit_samples(spec: SweepSpec) -> np.ndarray:
    u = sampling.sample(spec.sampling, spec.samples, len(spec.parameters), spec.seed,
                        [lv or max(2, round(spec.samples ** (1 / len(spec.parameters)))) for lv in spec.grid_levels]
                        if spec.sampling == "grid" else None)
    return u


def physical_samples(spec: SweepSpec) -> np.ndarray:
    u = unit_samples(spec)
    lo = np.array([p[1] for p in spec.parameters])
    hi = np.array([p[2] for p in spec.parameters])
    return lo + (hi - lo) * u


def scenario_batch(name: str, cfgs, soils, p: dict, base):
    """Metric arrays (n_variants, n_soils) of one scenario for a shard of variants."""
    from rcast_jax.scenarios import mobility
    from rcast_jax.scenarios.rover_runs import DriveSettings
    ns = max(len(soils), 1)
    if name == "tipover":
        rows = [mobility.tipover_angles(c) for c in cfgs]
        return {k: np.repeat(np.array([r[k] for r in rows])[:, None], ns, axis=1) for k in rows[0]}
    if name == "step_climb":
        s = DriveSettings(dt=5e-4, duration=p["duration_s"], rim_speed=p["rim_speed_m_s"], max_torque=60.0)
        fr = np.linspace(0.25, p["max_height_over_diameter"], int(p["heights"]))
        res = mobility.batch_step_climb(cfgs, mu=p["mu"], settings=s, fractions=fr, base=base)[0]
        return {k: np.repeat(np.asarray(v)[:, None], ns, axis=1) for k, v in res.items()}
    s = DriveSettings(dt=5e-4, duration=p["duration_s"], average_time=min(1.5, 0.5 * p["duration_s"]),
                      rim_speed=p["rim_speed_m_s"], pull=(name == "drawbar_pull"))
    if name == "flat_drive":
        return mobility.batch_flat_drive(cfgs, soils, settings=s, base=base)[0]
    if name == "drawbar_pull":
        return mobility.batch_drawbar_pull(cfgs, soils, slip=p["slip"], settings=s, base=base)[0]
    if name == "slope_climb":
        ang = np.linspace(0.0, p["max_angle_deg"], int(p["angles"]))
        return mobility.batch_slope_climb(cfgs, soils, angles_deg=ang, settings=s, base=base)[0]
    raise ValueError(name)


def manifest_for(spec: SweepSpec, n_shards: int) -> dict:
    from rcast_jax.io import provenance
    return {"sweep": spec.to_json(), "config_hash": spec.config_hash(), "seed": spec.seed, "n_variants": spec.samples,
            "shard_size": spec.shard_size, "n_shards": n_shards, "provenance": provenance(seed=spec.seed)}


def run_sweep(spec: SweepSpec, out: Path, progress=None, max_shards: int | None = None, process_index: int = 0,
              process_count: int = 1) -> dict:
    """Run (or resume) a sweep; returns a summary. ``max_shards`` stops early (tests of resumption)."""
    from rcast_jax.chassis import load_chassis
    from rcast_jax.terramechanics import load_soil

    pa, pq = _pa()
    out = Path(out)
    (out / "shards").mkdir(parents=True, exist_ok=True)
    n_shards = math.ceil(spec.samples / spec.shard_size)
    man_path = out / "manifest.json"
    if man_path.exists():
        old = json.loads(man_path.read_text())
        if old.get("config_hash") != spec.config_hash():
            raise ConfigError(out, None, f"holds a different sweep (hash {old.get('config_hash')}, this one "
                              f"{spec.config_hash()}); use a new --out directory", "an empty or matching directory")
    else:
        tmp = man_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(manifest_for(spec, n_shards), indent=2, default=str))
        os.replace(tmp, man_path)
    base = load_chassis(spec.chassis)
    soils = [load_soil(n) for n in spec.soils]
    values = physical_samples(spec)
    names = [p[0] for p in spec.parameters]
    done_before = sum(1 for i in range(n_shards) if (out / "shards" / f"shard_{i:05d}.parquet").exists())
    t0 = time.time()
    ran = 0
    for i in range(n_shards):
        if i % process_count != process_index:
            continue
        path = out / "shards" / f"shard_{i:05d}.parquet"
        if path.exists():
            continue
        if max_shards is not None and ran >= max_shards:
            break
        lo, hi = i * spec.shard_size, min((i + 1) * spec.shard_size, spec.samples)
        table = _run_shard(spec, base, soils, values[lo:hi], names, np.arange(lo, hi))
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(pa.Table.from_pydict(table), tmp)
        os.replace(tmp, path)
        ran += 1
        if progress is not None:
            progress(done_before + ran, n_shards)
    complete = all((out / "shards" / f"shard_{i:05d}.parquet").exists() for i in range(n_shards))
    if complete:
        tables = [pq.read_table(out / "shards" / f"shard_{i:05d}.parquet") for i in range(n_shards)]
        pq.write_table(pa.concat_tables(tables), out / "results.parquet.tmp")
        os.replace(out / "results.parquet.tmp", out / "results.parquet")
    return {"n_shards": n_shards, "ran": ran, "complete": complete, "wall_time_s": time.time() - t0}


def _run_shard(spec, base, soils, values, names, ids) -> dict:
    """One shard: build the variants (padded to the fixed shard size), run every scenario, return columns."""
    cfgs, reasons = [], []
    for row in values:
        try:
            cfgs.append(apply(base, spec.parameters, row))
            reasons.append("")
        except ConfigError as exc:
            cfgs.append(None)
            reasons.append(str(exc).replace(str(base.source), "<variant>"))
    valid = [c for c in cfgs if c is not None]
    pad_to = spec.shard_size
    run_cfgs = valid + [valid[0] if valid else base] * (pad_to - len(valid))
    results = {}
    if valid:
        for sc in spec.scenarios:
            res = scenario_batch(sc, run_cfgs, soils, spec.scenario_params[sc], base)
            results[sc] = {k: np.asarray(v)[: len(valid)] for k, v in res.items()}
    ns = max(len(soils), 1)
    soil_names = list(spec.soils) or [""]
    cols: dict[str, list] = {"variant_id": [], "soil": [], "valid": [], "invalid_reason": [], "mass_kg": []}
    for n in names:
        cols[n] = []
    metric_cols = {}
    for sc, res in results.items():
        for k in res:
            metric_cols[f"{sc}.{ {'flag': 'flag_code', 'flag_reason': 'flag'}.get(k, k) }"] = (sc, k)
    for c in metric_cols:
        cols[c] = []
    vi = 0
    for j, (cfg, why) in enumerate(zip(cfgs, reasons)):
        for si in range(ns):
            cols["variant_id"].append(int(ids[j]))
            cols["soil"].append(soil_names[si])
            cols["valid"].append(cfg is not None)
            cols["invalid_reason"].append(why)
            cols["mass_kg"].append(float(cfg.total_mass) if cfg is not None else float("nan"))
            for n, v in zip(names, values[j]):
                cols[n].append(float(v))
            for c, (sc, k) in metric_cols.items():
                if cfg is None:
                    cols[c].append("" if k == "flag_reason" else float("nan"))
                else:
                    v = results[sc][k][vi, si]
                    cols[c].append((v or "") if k == "flag_reason" else float(v))
        if cfg is not None:
            vi += 1
    for c, (sc, k) in metric_cols.items():
        if k == "flag":
            cols[c] = [int(x) if x == x else -1 for x in cols[c]]
    return cols
