"""Sweep jobs: chassis variants x soils through scenarios, in fixed-shape shards streamed through the device,
written to Parquet, resumable (a killed run restarted finishes with every row exactly once).

Layout of an output directory::

    manifest.json          sweep spec, config hash, seed, package versions, device, shard size and count
    shards/shard_00000.parquet ...   one file per shard, written atomically (temporary name, then rename)
    timing.json            wall time of every shard this directory has seen (appended per run; one
                           timing_process<k>.json per process of a multi-process run)
    results.parquet        all rows (rebuilt from the shards at the end)

Rows: one per (variant, soil) with the sampled parameters, total mass, validity (variants whose geometry
is impossible are kept with the reason and no metrics), and ``<scenario>.<metric>`` columns with a
``<scenario>.flag_code`` (0 fine, > 0 diverged, -1 invalid variant) and ``<scenario>.flag`` text column.

The path from the sweep file to the device is array code: the samples are one (variants x parameters)
array; a shard is a slice of it (padded to the fixed shard size), sent to the device in one transfer; each
scenario is one jitted program (:func:`rcast_jax.scenarios.arrays.stage`) that builds the environments,
runs the rollouts and reduces them to metrics there. Shards are pipelined: shard i+1 is dispatched (JAX
runs it asynchronously) before shard i's results are fetched, turned into columns and handed to a writer
thread, so building, running and writing overlap.
"""
from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import signal
import time
from pathlib import Path

import numpy as np

from rcast_jax.core.errors import ConfigError
from rcast_jax.design import sampling
from rcast_jax.design.sweepfile import SweepSpec

# Auto shard size (when the sweep file sets none). Accelerators: as many variants as keep the largest
# scenario batch under MAX_ENVS environments and under MEMORY_SHARE of the device memory at BYTES_PER_ENV
# (peak device memory per environment of the rollout, float32: 9.1-9.7 kB measured on an H100 at batch
# 32768-131072, results/bench/bench_h100.json; twice that here as a margin). Throughput on the H100 was
# 17.4 M env-steps/s at 32768 environments and 16.1 M at 131072, flat enough that fewer, larger shards win.
MAX_ENVS = 131072
BYTES_PER_ENV = 20_000
MEMORY_SHARE = 0.5
CPU_SHARD = 1024


def _pa():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:  # pragma: no cover
        raise RuntimeError("sweeps write Parquet: pip install 'rcast-jax[sweep]' (pyarrow)") from exc
    return pa, pq


def unit_samples(spec: SweepSpec) -> np.ndarray:
    levels = None
    if spec.sampling == "grid":
        levels = [lv or max(2, round(spec.samples ** (1 / len(spec.parameters)))) for lv in spec.grid_levels]
    return sampling.sample(spec.sampling, spec.samples, len(spec.parameters), spec.seed, levels)


def physical_samples(spec: SweepSpec) -> np.ndarray:
    u = unit_samples(spec)
    lo = np.array([p[1] for p in spec.parameters])
    hi = np.array([p[2] for p in spec.parameters])
    return lo + (hi - lo) * u


def plans_for(spec: SweepSpec, base=None):
    """(VariantSpace, [Plan per scenario]) of a sweep."""
    from rcast_jax.chassis import load_chassis
    from rcast_jax.chassis.variants import VariantSpace
    from rcast_jax.scenarios.arrays import Plan
    space = VariantSpace(base or load_chassis(spec.chassis), tuple(p[0] for p in spec.parameters))
    return space, [Plan.make(space, sc, spec.scenario_params[sc]) for sc in spec.scenarios]


def envs_per_variant(plans, n_soils: int) -> int:
    """The largest batch (environments per variant) any scenario of the sweep runs at once."""
    return max([max(n_soils, 1) * len(p.conditions()) if p.needs_soil else 1 for p in plans] + [1])


def auto_shard_size(plans, n_soils: int, samples: int) -> int:
    """Shard size from the device: CPU_SHARD on the CPU; on accelerators the most variants whose largest
    batch fits MAX_ENVS and MEMORY_SHARE of the device memory; a multiple of the local device count."""
    import jax
    n_dev = jax.local_device_count()
    dev = jax.local_devices()[0]
    per = envs_per_variant(plans, n_soils)
    if dev.platform == "cpu":
        n = CPU_SHARD
    else:
        try:
            limit = (dev.memory_stats() or {}).get("bytes_limit") or 16e9
        except Exception:  # noqa: BLE001 - a backend without memory statistics
            limit = 16e9
        n = int(min(MAX_ENVS * n_dev, MEMORY_SHARE * limit * n_dev / BYTES_PER_ENV) // per)
    n = max(1, min(n, samples))
    n = math.ceil(samples / math.ceil(samples / n))  # balanced: the last shard is not mostly padding
    return int(math.ceil(n / n_dev) * n_dev)


def manifest_for(spec: SweepSpec, n_shards: int, shard_size: int) -> dict:
    from rcast_jax.io import provenance
    return {"sweep": spec.to_json(), "config_hash": spec.config_hash(), "seed": spec.seed, "n_variants": spec.samples,
            "shard_size": shard_size, "n_shards": n_shards, "provenance": provenance(seed=spec.seed)}


def _fault(point: str) -> None:
    """Test hook: RCAST_SWEEP_KILL_AT = N kills this process (SIGKILL, no clean-up) at the N-th checkpoint
    of the pipeline (dispatch, fetch, temporary file written, rename), counted over the run."""
    at = os.environ.get("RCAST_SWEEP_KILL_AT")
    if at is None:
        return
    _fault.count = getattr(_fault, "count", 0) + 1
    if _fault.count == int(at):
        os.kill(os.getpid(), signal.SIGKILL)


class _Writer:
    """One background thread writing shards atomically (temporary name, then rename)."""

    def __init__(self):
        self.pool = cf.ThreadPoolExecutor(max_workers=1, thread_name_prefix="rcast-shard-writer")
        self.futures: list[cf.Future] = []

    def submit(self, path: Path, cols: dict):
        self.check()
        self.futures.append(self.pool.submit(_write_shard, path, cols))

    def check(self):
        for f in [f for f in self.futures if f.done()]:
            f.result()  # re-raise a failed write here
            self.futures.remove(f)

    def close(self):
        self.pool.shutdown(wait=True)
        for f in self.futures:
            f.result()


def _write_shard(path: Path, cols: dict) -> None:
    pa, pq = _pa()
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(pa.Table.from_pydict(cols), tmp)
    _fault("written")
    os.replace(tmp, path)
    _fault("renamed")


def _shard_path(out: Path, i: int) -> Path:
    return out / "shards" / f"shard_{i:05d}.parquet"


def run_sweep(spec: SweepSpec, out: Path, progress=None, max_shards: int | None = None, process_index: int = 0,
              process_count: int = 1, log=None, shard_size: int | None = None) -> dict:
    """Run (or resume) a sweep; returns a summary. ``max_shards`` stops early (tests of resumption);
    ``progress(done, total)`` counts simulated env-steps; ``log`` gets one line per shard. Without a shard
    size in the file or ``shard_size``, it is chosen from the device (halved once per out-of-memory error
    before the first shard is written)."""
    out = Path(out)
    (out / "shards").mkdir(parents=True, exist_ok=True)
    space, plans = plans_for(spec)
    man_path = out / "manifest.json"
    if man_path.exists():
        old = json.loads(man_path.read_text())
        if old.get("config_hash") != spec.config_hash():
            raise ConfigError(out, None, f"holds a different sweep (hash {old.get('config_hash')}, this one "
                              f"{spec.config_hash()}); use a new --out directory", "an empty or matching directory")
        shard_size = int(old["shard_size"])  # a resumed sweep keeps its shard boundaries
    else:
        shard_size = spec.shard_size or shard_size or auto_shard_size(plans, len(spec.soils), spec.samples)
        _write_json(man_path, manifest_for(spec, math.ceil(spec.samples / shard_size), shard_size))
    try:
        return _run(spec, out, space, plans, shard_size, progress, max_shards, process_index, process_count, log)
    except Exception as exc:  # noqa: BLE001 - only an out-of-memory before any shard is handled here
        auto_first = (spec.shard_size is None and shard_size > 1 and process_count == 1
                      and not any((out / "shards").glob("shard_*.parquet")))
        if not (auto_first and "RESOURCE_EXHAUSTED" in str(exc)):
            raise
        if log is not None:
            log(f"out of device memory at shard size {shard_size}; trying {shard_size // 2}")
        man_path.unlink()
        return run_sweep(spec, out, progress, max_shards, process_index, process_count, log,
                         shard_size=shard_size // 2)


def _run(spec, out, space, plans, shard_size, progress, max_shards, process_index, process_count, log) -> dict:
    import jax

    from rcast_jax.scenarios.arrays import soil_table
    from rcast_jax.terramechanics import load_soil

    n_soils = len(spec.soils)
    n_shards = math.ceil(spec.samples / shard_size)
    soils = soil_table([load_soil(n) for n in spec.soils]) if spec.soils else None
    values = physical_samples(spec)
    todo = [i for i in range(n_shards) if i % process_count == process_index and not _shard_path(out, i).exists()]
    if max_shards is not None:
        todo = todo[:max_shards]
    steps_per_variant = sum(p.steps_per_variant(n_soils) for p in plans)
    total = steps_per_variant * sum(min(shard_size, spec.samples - i * shard_size) for i in todo)
    done_steps = 0
    sharding = _batch_sharding()
    writer = _Writer()
    timings = []
    name = "timing.json" if process_count == 1 else f"timing_process{process_index}.json"  # one file per process
    timing = _TimingLog(out / name, shard_size, process_index, process_count)
    t0 = time.time()
    pending = None
    try:
        for i in todo + [None]:
            launched = None
            if i is not None:
                lo, hi = i * shard_size, min((i + 1) * shard_size, spec.samples)
                t_disp = time.time()
                rows = _padded(values[lo:hi], shard_size)
                rows = jax.device_put(rows.astype(_float_dtype()), sharding)  # the shard's one transfer
                from rcast_jax.scenarios.arrays import stage
                launched = (i, lo, hi, {p.scenario: stage(p, rows, soils) for p in plans}, t_disp)
                _fault("dispatched")
            if pending is not None:
                j, lo_j, hi_j, outs, t_disp = pending
                fetched = {}
                for p in plans:  # in dispatch order; each fetch returns when that program has run
                    fetched[p.scenario] = jax.device_get(outs[p.scenario])
                    done_steps += p.steps_per_variant(n_soils) * (hi_j - lo_j)
                    if progress is not None:
                        progress(done_steps, max(total, 1))
                _fault("fetched")
                cols = shard_columns(spec, space, values[lo_j:hi_j], np.arange(lo_j, hi_j), fetched)
                writer.submit(_shard_path(out, j), cols)
                wall = time.time() - t_disp
                timings.append({"shard": j, "variants": hi_j - lo_j, "wall_s_since_dispatch": wall,
                                "finished_at_s": time.time() - t0})
                timing.update(timings, time.time() - t0)  # after every shard: a killed run keeps its timings
                if log is not None:
                    log(f"shard {j + 1}/{n_shards}: {hi_j - lo_j} variants, {wall:.1f} s since dispatch")
            pending = launched
    finally:
        writer.close()
    complete = all(_shard_path(out, i).exists() for i in range(n_shards))
    if complete:  # any process that sees the last shard written assembles (atomic: identical content)
        assemble(out, n_shards, spec)
    return {"n_shards": n_shards, "shard_size": shard_size, "ran": len(timings), "complete": complete,
            "wall_time_s": time.time() - t0, "env_steps": done_steps}


def _float_dtype():
    import jax.numpy as jnp
    return np.dtype(jnp.asarray(0.0).dtype)


def _batch_sharding():
    """Rows split over all local devices along the variant axis (one device: None, a plain transfer)."""
    import jax
    if jax.local_device_count() == 1:
        return None
    from jax.sharding import Mesh, NamedSharding, PartitionSpec
    return NamedSharding(Mesh(np.array(jax.local_devices()), ("batch",)), PartitionSpec("batch"))


def _padded(rows: np.ndarray, size: int) -> np.ndarray:
    """Rows padded to the fixed shard size with copies of the first row (their results are dropped)."""
    if len(rows) == size:
        return rows
    return np.concatenate([rows, np.repeat(rows[:1], size - len(rows), axis=0)])


def shard_columns(spec: SweepSpec, space, values: np.ndarray, ids: np.ndarray, fetched: dict) -> dict:
    """Columns of one shard (rows = variants x soils, variant-major) from the fetched metric arrays."""
    from rcast_jax.scenarios.arrays import flag_text
    n = len(ids)
    ns = max(len(spec.soils), 1)
    first = fetched[spec.scenarios[0]]
    code = np.asarray(first["code"])[:n]
    valid = code == 0
    rep = lambda a: np.repeat(np.asarray(a)[:n], ns, axis=0)  # noqa: E731  (per variant -> per row)
    reasons = np.array(space.reasons, dtype=object)
    cols = {"variant_id": rep(ids).astype(np.int64), "soil": np.tile(np.array(list(spec.soils) or [""], dtype=object), n),
            "valid": rep(valid), "invalid_reason": rep(reasons[code]),
            "mass_kg": rep(np.where(valid, np.asarray(first["mass_kg"], dtype=float)[:n], np.nan))}
    for k, (name, _, _) in enumerate(spec.parameters):  # the values simulated (integer fields rounded)
        cols[name] = rep(np.round(values[:, k]) if space.setters[k].integer else values[:, k])
    for sc in spec.scenarios:
        res = fetched[sc]
        per_row = lambda a: np.asarray(a)[:n].reshape(n * ns) if np.ndim(a) == 2 else rep(a)  # noqa: E731
        for k, v in res.items():
            if k in ("code", "mass_kg", "flag"):
                continue
            cols[f"{sc}.{k}"] = per_row(v).astype(float)
        flag = per_row(res["flag"]).astype(np.int64)
        cols[f"{sc}.flag_code"] = flag
        cols[f"{sc}.flag"] = flag_text(flag)
    return {k: list(v) if v.dtype == object else v for k, v in cols.items()}


def assemble(out: Path, n_shards: int, spec: SweepSpec) -> None:
    """results.parquet from the shards, after checking that every (variant, soil) row is there exactly once."""
    pa, pq = _pa()
    tables = [pq.read_table(_shard_path(out, i)) for i in range(n_shards)]
    table = pa.concat_tables(tables)
    ids = table.column("variant_id").to_numpy()
    ns = max(len(spec.soils), 1)
    counts = np.bincount(ids, minlength=spec.samples)
    if len(ids) != spec.samples * ns or np.any(counts != ns):
        raise RuntimeError(f"{out}: the shards hold {len(ids)} rows, not {spec.samples} x {ns} each once")
    tmp = out / f"results.parquet.{os.getpid()}.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, out / "results.parquet")


def _write_json(path: Path, obj, default=str) -> None:
    """JSON written atomically (temporary name, then rename)."""
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=default))
    os.replace(tmp, path)


class _TimingLog:
    """``timing.json``: one entry per run of this directory (earlier runs kept), rewritten after each shard."""

    def __init__(self, path: Path, shard_size: int, process_index: int, process_count: int):
        import jax
        self.path = path
        self.runs = json.loads(path.read_text())["runs"] if path.exists() else []
        self.run = {"shard_size": shard_size, "wall_s": 0.0, "shards": [],
                    "device": str(jax.local_devices()[0].device_kind), "device_count": jax.local_device_count(),
                    "process_index": process_index, "process_count": process_count}

    def update(self, shards: list, wall: float) -> None:
        self.run.update(shards=list(shards), wall_s=wall)
        _write_json(self.path, {"runs": self.runs + [self.run]})
