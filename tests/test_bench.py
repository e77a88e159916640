"""A tiny run of the benchmark code keeps it working (no timing is asserted: timings belong in results/)."""
from __future__ import annotations

import json

import numpy as np

from rcast_jax.bench import suites
from rcast_jax.cli.main import main as rcast

RANK_PROMOTION = "allow"  # MJX relies on implicit rank promotion internally


def test_bench_command_writes_json_and_plot(tmp_path):
    out = tmp_path / "b"
    assert rcast(["bench", "--suite", "rover,testbed", "--batch", "2", "--testbed-batch", "4", "--steps", "5",
                  "--out", str(out)]) == 0
    rep = json.loads((out / "bench.json").read_text())
    assert {"hardware", "rover", "testbed", "ratios", "wall_time_s"} <= set(rep)
    row = rep["rover"][0]
    assert row["batch"] == 2 and row["env_steps_per_s"] > 0 and row["compile_s"] > 0
    assert np.isfinite(row["flops_per_env_step"]) and row["flops_per_env_step"] > 0
    assert rep["testbed"][0]["wheel_steps_per_s"] > 0
    assert (out / "bench_throughput.png").stat().st_size > 0


def test_c_mujoco_baseline_runs_on_the_cpu_while_the_parent_holds_a_device():
    """The parent holds device memory (as the GPU bench does); the spawned workers run with JAX on the CPU
    only and drive the rover forward, by less than the commanded rim speed x time (it starts at rest)."""
    import jax
    held = jax.device_put(np.ones(1 << 16))  # the parent's device allocation stays alive during the run
    r = suites.c_mujoco_baseline(steps=400, processes=2)
    assert held.devices() and r["processes"] == 2 and r["aggregate_steps_per_s"] > 0
    assert r["worker_jax_backends"] == ["cpu"]
    dx = r["final_x_m"] - r["start_x_m"]
    assert 0.0 < dx < 0.2 * 400 * 5e-4, dx


def test_sweep_shard_case_counts_its_env_steps():
    r = suites.sweep_case(n_variants=4, duration=0.005, repeats=1)
    assert r["env_steps"] == 4 * 4 * 10 and r["env_steps_per_s"] > 0 and r["shard_s"] > 0


def test_build_case_builds_the_batch():
    r = suites.build_case(n_variants=50, repeats=1)
    assert r["envs"] == 200 and r["build_s"] > 0 and r["first_call_s"] >= r["build_s"]
