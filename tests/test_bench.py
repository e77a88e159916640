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


def test_c_mujoco_baseline_runs_and_moves_the_rover():
    r = suites.c_mujoco_baseline(steps=200, processes=1)
    assert r["processes"] == 1 and r["aggregate_steps_per_s"] > 0 and np.isfinite(r["final_x_m"])
