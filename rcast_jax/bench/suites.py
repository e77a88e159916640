"""Benchmark suites. Every timing blocks on the result, warms up, repeats, and reports median and spread;
compile time is measured apart (the first call of a new shape)."""
from __future__ import annotations

import math
import multiprocessing as mp
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np


def hardware() -> dict:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    d = jax.devices()[0]
    import mujoco
    return {"device_platform": d.platform, "device_kind": d.device_kind, "device_count": jax.device_count(),
            "cpu_model": cpu, "cpu_cores": os.cpu_count(), "jax": jax.__version__, "mujoco": mujoco.__version__,
            "python": platform.python_version(), "x64": bool(jax.config.jax_enable_x64)}


def _peak_memory():
    try:
        st = jax.devices()[0].memory_stats() or {}
        return st.get("peak_bytes_in_use")
    except Exception:  # noqa: BLE001 - CPU backends have no memory stats
        return None


def _time(fn, args, repeats=3):
    t0 = time.perf_counter()
    out = fn(*args)
    jax.block_until_ready(out)
    compile_s = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return compile_s, float(np.median(times)), float(np.max(times) - np.min(times)), out


def _cost(fn, args):
    try:
        ca = fn.lower(*args).compile().cost_analysis()
        if isinstance(ca, (list, tuple)):
            ca = ca[0]
        return float(ca.get("flops", float("nan"))), float(ca.get("bytes accessed", float("nan")))
    except Exception:  # noqa: BLE001
        return float("nan"), float("nan")


# ------------------------------------------------------------------------------------------- rover
def rover_case(batches, steps=400, variants=False, repeats=3, dt=5e-4, progress=None):
    from rcast_jax.chassis import load_chassis
    from rcast_jax.scenarios import mobility
    from rcast_jax.scenarios.rover_runs import DriveSettings, Env, gravity_vector, initial_pose, make_kernel
    from rcast_jax.terramechanics import load_soil

    cfg = load_chassis("rb_val")
    s = DriveSettings(dt=dt, duration=steps * dt, average_time=0.25 * steps * dt)
    run, rover0, _ = make_kernel(cfg, s)
    soils = [load_soil(n).replace(name="soil") for n in ("dry_sand", "lete_sand", "lunar_soil", "mars_simulant")]
    rows = []
    for B in batches:
        rng = np.random.default_rng(0)
        if variants:
            cfgs = [cfg.replace(wheel_radius=float(rng.uniform(0.1, 0.15)), body_mass=float(rng.uniform(30, 50)),
                                bogie_pivot=(float(rng.uniform(0.15, 0.25)), -0.15)) for _ in range(min(B, 64))]
        else:
            cfgs = [cfg]
        envs = []
        proto = []
        for i, c in enumerate(cfgs):
            q0 = initial_pose(c, rover0.layout, 0.0, 0.0)
            proto.append(Env(params=c.params(), ground=mobility._soil_ground(c, soils[i % len(soils)] if variants
                                                                            else soils[0]),
                             terrain=mobility.terrain_lib.flat(0.0), gravity=jnp.asarray(gravity_vector(c.gravity)),
                             slip=jnp.asarray(0.0), q0=jnp.asarray(q0)))
        idx = np.arange(B) % len(proto)
        stacked = jax.tree_util.tree_map(lambda *x: jnp.stack([jnp.asarray(v) for v in x]), *proto)
        envs = jax.tree_util.tree_map(lambda x: x[idx], stacked)
        try:
            comp, med, spread, _ = _time(run, (envs,), repeats)
        except Exception as exc:  # noqa: BLE001 - out of memory ends the sweep over batch sizes
            rows.append({"batch": B, "error": f"{type(exc).__name__}: {str(exc)[:200]}"})
            break
        flops, bytes_ = _cost(run, (envs,))
        env_steps = B * steps / med
        rows.append({"batch": B, "steps": steps, "dt": dt, "compile_s": comp, "run_s": med, "spread_s": spread,
                     "env_steps_per_s": env_steps, "sim_s_per_wall_s": env_steps * dt,
                     # XLA's cost analysis counts a while loop's body once: the scan body is one step of all envs
                     "flops_per_env_step": flops / B, "bytes_per_env_step": bytes_ / B,
                     "peak_device_bytes": _peak_memory()})
        if rows[-1]["peak_device_bytes"]:
            rows[-1]["bytes_per_env"] = rows[-1]["peak_device_bytes"] / B
        if progress:
            progress(B)
    return rows


# ------------------------------------------------------------------------------------------- testbed
def testbed_case(batches, repeats=3, progress=None):
    from rcast_jax.scenarios import testbed, treads
    from rcast_jax.terramechanics import ModelSpec, load_soil
    rows = []
    soil = load_soil("dry_sand")
    ids, wheels = zip(*treads.five_treads())
    st = testbed.TestbedSettings(duration=0.5, average_time=0.1, trials=1, variability=0.0)
    spec = ModelSpec(effects=("grouser_thrust",), quad_order=8)
    steps = int(round(st.duration / st.dt))
    for B in batches:
        slips = np.linspace(0.05, 0.8, max(1, B // len(wheels) + 1))
        cases, _ = testbed.make_cases([soil], list(wheels), [30.0], slips, st)
        cases = jax.tree_util.tree_map(lambda x: x[:B] if x.ndim and x.shape[0] >= B else x, cases)
        cases = jax.tree_util.tree_map(lambda x: jnp.resize(x, (B,) + x.shape[1:]) if x.ndim else x, cases)
        fn = jax.jit(lambda c: testbed.simulate_means(c, spec, st, checkpoint=False))
        try:
            comp, med, spread, _ = _time(fn, (cases,), repeats)
        except Exception as exc:  # noqa: BLE001
            rows.append({"batch": B, "error": f"{type(exc).__name__}: {str(exc)[:200]}"})
            break
        rows.append({"batch": B, "steps": steps, "compile_s": comp, "run_s": med, "spread_s": spread,
                     "wheel_steps_per_s": B * steps / med, "peak_device_bytes": _peak_memory()})
        if progress:
            progress(B)
    return rows


# ------------------------------------------------------------------------------------------- fitting
def fit_case(n_batch=256, repeats=2):
    from rcast_jax.fitting import FitSettings, engine, synthetic
    from rcast_jax.fitting.data import prepare
    from rcast_jax.fitting.models import SteadyModel
    from rcast_jax.fitting.space import Space
    from rcast_jax.terramechanics import load_soil, make_wheel
    true, init = load_soil("lete_sand"), load_soil("dry_sand")
    free = ("n", "k_phi", "cohesion", "friction_angle_deg", "shear_modulus")
    space = Space(free)
    u0 = space.from_physical({n: float(init.get(n)) for n in free})
    ds = synthetic.make_dataset(true, [("w", make_wheel(0.1, 0.06))], [20.0, 40.0, 80.0],
                                [0.05, 0.1, 0.2, 0.3, 0.45, 0.6, 0.75], trials=2, seed=0)  # 42 trials, 126 points
    data = prepare(ds)[0]
    st = FitSettings()
    t0 = time.perf_counter()
    engine.fit(SteadyModel(), space, init, data, u0, st)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        engine.fit(SteadyModel(), space, init, data, u0, st)
        times.append(time.perf_counter() - t0)
    out = {"points": int(np.sum(np.asarray(data.mask))), "single_first_call_s": first,
           "single_fit_s": float(np.median(times))}
    if n_batch:
        datas = [prepare(synthetic.make_dataset(true, [("w", make_wheel(0.1, 0.06))], [20.0, 40.0, 80.0],
                                                [0.05, 0.1, 0.2, 0.3, 0.45, 0.6, 0.75], trials=2, seed=s))[0]
                 for s in range(min(n_batch, 16))]
        idx = np.arange(n_batch) % len(datas)
        stacked = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *datas)
        batch = jax.tree_util.tree_map(lambda x: x[idx], stacked)
        t0 = time.perf_counter()
        engine.fit_many(SteadyModel(), space, init, batch, u0, st)
        first_b = time.perf_counter() - t0
        t0 = time.perf_counter()
        engine.fit_many(SteadyModel(), space, init, batch, u0, st)
        out.update({"batch": n_batch, "batched_first_call_s": first_b, "batched_fit_s": time.perf_counter() - t0})
    return out


DISCOVER_CASES = (("slip_sinkage", ("slip_sinkage",)), ("slip_sinkage+bulldozing", ("slip_sinkage", "bulldozing")),
                  ("none", ()))


DISCOVER_SLIPS = (-0.4, -0.2, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)


def discover_case(cases=DISCOVER_CASES, trials=5, seed=11, timeout_s=1800, slips=DISCOVER_SLIPS, on_row=None):
    """End-to-end ``rcast discover`` on synthetic data sets (2 wheels x 2 loads x slips x trials: 200 rows by
    default, lete_sand plus the hidden effects, noise per trial), each in a fresh process: the wall time
    includes start-up, compilation and the report, i.e. what a user waits for. Each set runs twice with a
    persistent compilation cache that starts empty: ``wall_s`` cold, ``warm_wall_s`` the second run. The
    workflow's own phase times (base fit, each round) are in the log lines of ``rcast discover``."""
    import json
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from rcast_jax.fitting import synthetic
    from rcast_jax.terramechanics import ModelSpec, load_soil, make_wheel
    from rcast_jax.wheeldata import write_csv

    wheels = [("smooth", make_wheel(0.1, 0.06)), ("g12", make_wheel(0.1, 0.06, 12, 0.008))]
    slips = list(slips)
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, hidden in cases:
            ds = synthetic.make_dataset(load_soil("lete_sand"), wheels, [30.0, 70.0], slips, trials=trials, seed=seed,
                                        spec=ModelSpec(effects=hidden))
            csv = Path(tmp) / f"{name}.csv"
            write_csv(csv, ds)
            env = dict(os.environ, RCAST_PROGRESS="0", RCAST_COMPILE_CACHE=str(Path(tmp) / f"cache_{name}"))
            walls = []
            for run in ("cold", "warm"):
                t0 = time.perf_counter()
                r = subprocess.run([sys.executable, "-m", "rcast_jax.cli.main", "discover", str(csv), "--out",
                                    str(Path(tmp) / f"{name}_{run}")], capture_output=True, text=True, env=env,
                                   timeout=timeout_s)
                walls.append(time.perf_counter() - t0)
                if r.returncode != 0:
                    break
            row = {"case": name, "hidden": list(hidden), "rows": len(ds), "wall_s": walls[0],
                   "warm_wall_s": walls[-1] if len(walls) == 2 else None, "rc": r.returncode}
            if r.returncode == 0:
                d = json.loads((Path(tmp) / f"{name}_warm" / "discovery.json").read_text())
                row.update(selected=d["selected_effects"], gap_before=d["gap_before"], gap_after=d["gap_after"],
                           exact=sorted(d["selected_effects"]) == sorted(hidden))
            else:
                row["error"] = r.stderr[-1000:]
            out.append(row)
            if on_row is not None:  # e.g. save the rows so far: a run stopped by a time limit keeps them
                on_row(out)
    return out


# ------------------------------------------------------------------------------------------- gradient
def grad_case(batch=64, steps=1000, dt=5e-4):
    """value_and_grad of a rollout quantity through ``steps`` steps (checkpointed) vs the forward pass."""
    from rcast_jax import terrain as terrain_lib
    from rcast_jax.chassis import build_rover, load_chassis, with_params
    from rcast_jax.scenarios import mobility
    from rcast_jax.scenarios.rover_runs import initial_pose
    from rcast_jax.sim.step import initial_data, step
    from rcast_jax.terramechanics import load_soil
    cfg = load_chassis("rb_val")
    rover0, _ = build_rover(cfg, dt)
    soil = load_soil("dry_sand").replace(name="soil")
    q0 = jnp.asarray(initial_pose(cfg, rover0.layout, 0.0, 0.0))
    flat = terrain_lib.flat(0.0)
    torque = jnp.full(6, 4.0)

    def final_x(theta, checkpoint):
        k_phi, radius = theta
        p = cfg.params().replace(wheel_radius=radius)
        rover = with_params(rover0, cfg, p)
        ground = mobility._soil_ground(cfg, soil.set(k_phi=k_phi))

        def body(d, _):
            d, _ = step(rover, d, flat, ground, torque)
            return d, None
        if checkpoint:
            body = jax.checkpoint(body)
        d, _ = jax.lax.scan(body, initial_data(rover, q0), None, length=steps)
        return d.qpos[0]

    thetas = jnp.stack([jnp.full(batch, float(soil.k_phi)), jnp.linspace(0.11, 0.14, batch)], axis=1)
    fwd = jax.jit(jax.vmap(lambda th: final_x(th, False)))
    vg = jax.jit(jax.vmap(jax.value_and_grad(lambda th: final_x(th, True))))
    c1, t_fwd, s1, _ = _time(fwd, (thetas,), 2)
    c2, t_vg, s2, (v, g) = _time(vg, (thetas,), 2)
    return {"batch": batch, "steps": steps, "forward_s": t_fwd, "value_and_grad_s": t_vg,
            "grad_over_forward": t_vg / t_fwd, "compile_forward_s": c1, "compile_grad_s": c2,
            "grad_finite": bool(np.all(np.isfinite(np.asarray(g)))),
            "fwd_env_steps_per_s": batch * steps / t_fwd, "grad_env_steps_per_s": batch * steps / t_vg}


# ------------------------------------------------------------------------------------------- sweep shard
def sweep_case(n_variants=10000, soils=("dry_sand", "lete_sand", "lunar_soil", "mars_simulant"), duration=2.0,
               repeats=2):
    """A whole sweep shard end to end: rb_example's parameter space, ``n_variants`` variants x 4 soils flat
    drive in one shard, through ``rcast_jax.design.sweep.run_sweep`` (sampling, the shard's transfer, the
    array-built environments, the rollouts, the metrics, the fetch, the columns, the Parquet write). The
    first run compiles; the later runs (fresh output directories) are timed as env-steps/s, to set beside
    the kernel's figure of the rover case at the same batch."""
    import dataclasses
    import tempfile
    from pathlib import Path

    from rcast_jax.design import sweep
    from rcast_jax.design.sweepfile import load_sweep
    repo = Path(__file__).resolve().parents[2]
    spec = load_sweep(repo / "sweeps" / "rb_example.toml")
    spec = dataclasses.replace(spec, name="bench_shard", samples=n_variants, shard_size=n_variants, soils=tuple(soils),
                               scenarios=("flat_drive",),
                               scenario_params={"flat_drive": dict(spec.scenario_params["flat_drive"],
                                                                   duration_s=duration)})
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats + 1):
            t0 = time.perf_counter()
            summary = sweep.run_sweep(spec, Path(tmp) / f"run{k}")
            walls.append(time.perf_counter() - t0)
    steps = summary["env_steps"]
    wall = float(np.median(walls[1:]))
    return {"variants": n_variants, "soils": len(soils), "envs": n_variants * len(soils),
            "steps": int(round(duration / 5e-4)), "env_steps": steps, "first_run_s": walls[0], "shard_s": wall,
            "spread_s": float(np.max(walls[1:]) - np.min(walls[1:])), "env_steps_per_s": steps / wall,
            "what": "sample + transfer + build + run + fetch + columns + Parquet write, one shard"}


# ------------------------------------------------------------------------------------------- batch build
def build_case(n_variants=100000, repeats=3):
    """Building a batch from parameter arrays: rb_example's space, ``n_variants`` Sobol rows x 4 soils -> the
    flat-drive environments (model parameters, tread, soil, terrain, gravity, flat-ground pose, validity) on the
    device; the first call compiles, the median of the repeats is the build time."""
    from pathlib import Path

    from rcast_jax.design.sweep import physical_samples, plans_for
    from rcast_jax.design.sweepfile import load_sweep
    from rcast_jax.scenarios import arrays
    from rcast_jax.terramechanics import load_soil
    import dataclasses
    spec = load_sweep(Path(__file__).resolve().parents[2] / "sweeps" / "rb_example.toml")
    spec = dataclasses.replace(spec, samples=n_variants)
    _, plans = plans_for(spec)
    plan = next(p for p in plans if p.scenario == "flat_drive")
    soils = arrays.soil_table([load_soil(n) for n in spec.soils])
    t0 = time.perf_counter()
    rows_host = physical_samples(spec)
    sample_s = time.perf_counter() - t0
    build = jax.jit(lambda r, s: arrays._soil_envs_jit(plan, r, s))
    times = []
    for k in range(repeats + 1):
        t0 = time.perf_counter()
        rows = jax.device_put(rows_host.astype(np.dtype(jnp.asarray(0.0).dtype)))
        jax.block_until_ready(build(rows, soils))
        times.append(time.perf_counter() - t0)
    return {"variants": n_variants, "envs": n_variants * len(spec.soils), "sample_s": sample_s,
            "first_call_s": times[0], "build_s": float(np.median(times[1:])),
            "what": "transfer of the (variants x parameters) array + jitted build of the batched environments"}


# ------------------------------------------------------------------------------------------- CPU baselines
def _c_mujoco_worker(args):
    steps, seed = args
    import mujoco

    from rcast_jax.bench.numpy_soil import NumpySoil
    from rcast_jax.chassis import load_chassis
    from rcast_jax.chassis.model import build_rover
    from rcast_jax.scenarios.rover_runs import initial_pose
    from rcast_jax.terramechanics import load_soil
    cfg = load_chassis("rb_val")
    rover, m = build_rover(cfg, 5e-4)
    lay = rover.layout
    d = mujoco.MjData(m)
    d.qpos[:] = initial_pose(cfg, lay, 0.0, 0.0)
    soil = NumpySoil(load_soil("dry_sand"), cfg.wheel_radius, cfg.wheel_width)
    wb = list(lay.wheel_body)
    wq, wd = list(lay.wheel_qpos), list(lay.wheel_dof)
    omega = 0.2 / cfg.wheel_radius
    theta0 = d.qpos[wq].copy()
    t0 = time.perf_counter()
    for k in range(steps):
        mujoco.mj_step1(m, d)
        c = d.xpos[wb]
        vel = np.zeros((6, 6))
        for i, b in enumerate(wb):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel[i], 0)
        v = vel[:, 3:]
        w = vel[:, :3]
        h = cfg.wheel_radius - c[:, 2]
        fx, fz, tq = soil.forces(h, v[:, 0], w[:, 1])
        fz = fz - np.where(h > 0, soil.damping * v[:, 2], 0.0)
        d.xfrc_applied[:] = 0.0
        d.xfrc_applied[wb, 0] = fx
        d.xfrc_applied[wb, 2] = fz
        d.xfrc_applied[wb, 4] = -tq
        t = k * m.opt.timestep
        d.ctrl[:] = np.clip(200.0 * (theta0 + omega * t - d.qpos[wq]) + 20.0 * (omega - d.qvel[wd]), -40, 40)
        mujoco.mj_step2(m, d)
    rate = steps / (time.perf_counter() - t0)
    return rate, float(d.qpos[0]), float(initial_pose(cfg, lay, 0.0, 0.0)[0]), jax.default_backend()


# The baseline workers must never touch an accelerator: the parent may hold the whole device (JAX
# preallocates most of a GPU's memory), and a worker asking CUDA for memory then fails or hangs.
_CPU_ONLY_ENV = {"JAX_PLATFORMS": "cpu", "CUDA_VISIBLE_DEVICES": "", "XLA_PYTHON_CLIENT_PREALLOCATE": "false"}


def c_mujoco_baseline(steps=3000, processes=None):
    """C MuJoCo (mj_step1 / mj_step2) with the wheel-soil forces in numpy, one process per CPU core. The
    workers are spawned with JAX on the CPU only (their jax is used for nothing but loading configs)."""
    n = processes or os.cpu_count() or 1
    ctx = mp.get_context("spawn")
    saved = {k: os.environ.get(k) for k in _CPU_ONLY_ENV}
    os.environ.update(_CPU_ONLY_ENV)  # inherited by the spawned workers at start
    try:
        t0 = time.perf_counter()
        with ctx.Pool(n) as pool:
            res = pool.map(_c_mujoco_worker, [(steps, i) for i in range(n)])
        wall = time.perf_counter() - t0
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    per = [r[0] for r in res]
    return {"processes": n, "steps_per_process": steps, "steps_per_s_per_process_median": float(np.median(per)),
            "aggregate_steps_per_s": float(np.sum(per)), "wall_s_including_startup": wall,
            "final_x_m": res[0][1], "start_x_m": res[0][2], "worker_jax_backends": sorted({r[3] for r in res})}


del math
