"""Synthetic single-wheel data from our own model with known parameters and noise (seeded)."""
from __future__ import annotations

import numpy as np

from rcast_jax.terramechanics import ModelSpec, Soil, Wheel
from rcast_jax.wheeldata import WheelDataset

DEFAULT_NOISE = (0.3, 0.03, 0.0005)  # std of drawbar pull [N], torque [N m], sinkage [m] per trial


def make_dataset(soil: Soil, wheels: list[tuple[str, Wheel]], loads, slips, trials: int = 3,
                 noise=DEFAULT_NOISE, seed: int = 0, spec: ModelSpec = ModelSpec(), source="synthetic") -> WheelDataset:
    """Steady-state predictions plus independent Gaussian noise per trial and quantity."""
    from rcast_jax.scenarios import testbed

    ids, ws = zip(*wheels)
    ds = testbed.run([soil], [soil.name], list(ws), list(ids), loads, slips, "steady", spec,
                     testbed.TestbedSettings(trials=trials, variability=0.0))
    rng = np.random.default_rng(seed)
    cols = ds.to_columns()
    for q, sd in zip(("drawbar_pull_N", "torque_Nm", "sinkage_m"), noise):
        cols[q] = np.asarray(cols[q]) + rng.normal(0.0, sd, len(ds))
    cols["mode"] = np.full(len(ds), "synthetic")
    return WheelDataset.from_columns(cols, source=source)
