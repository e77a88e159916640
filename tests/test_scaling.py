"""Scaling by counting, not timing (issue 12, item 3): a sweep of 10 and one of 10,000 variants compile the
same number of XLA programs and make the same number of host-to-device transfers (every transfer counted,
explicit or implicit, from JAX's transfer-guard log); likewise the testbed's case construction."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from rcast_jax.core.counting import count_compiles, count_transfers
from rcast_jax.design import sweep
from rcast_jax.design.sweepfile import load_sweep

RANK_PROMOTION = "allow"  # MJX internals broadcast implicitly
REPO = Path(__file__).resolve().parents[1]


def _spec(n):
    """rb_example's space, soils and scenarios, with rollouts of two steps (the counts do not depend on it)."""
    spec = load_sweep(REPO / "sweeps" / "rb_example.toml")
    sp = dict(spec.scenario_params)
    sp["step_climb"] = dict(sp["step_climb"], duration_s=0.001)
    sp["flat_drive"] = dict(sp["flat_drive"], duration_s=0.001)
    sp["tipover"] = {}
    return dataclasses.replace(spec, samples=n, shard_size=n, scenario_params=sp,
                               scenarios=spec.scenarios + ("tipover",))


def _counted_sweep(n, out):
    with count_compiles() as c, count_transfers() as t:
        summary = sweep.run_sweep(_spec(n), out)
    assert summary["complete"]
    return c["n"], t["n"], t["shapes"]


def test_sweep_compiles_and_transfers_do_not_grow_with_the_batch(tmp_path):
    _counted_sweep(3, tmp_path / "warm")  # one-off set-up: model build, caches
    c10, t10, s10 = _counted_sweep(10, tmp_path / "n10")
    c10k, t10k, s10k = _counted_sweep(10_000, tmp_path / "n10k")
    assert c10 == c10k and c10 > 0, (c10, c10k)
    assert t10 == t10k, (t10, t10k, s10, s10k)
    # exactly one transfer carries the variants: the shard's (variants x parameters) array
    assert sum(s.startswith("float64[10000,") for s in s10k) == 1, s10k
    import pyarrow.parquet as pq
    t = pq.read_table(tmp_path / "n10k" / "results.parquet").to_pydict()
    valid = np.asarray(t["valid"])
    assert len(valid) == 40_000 and valid.mean() > 0.9
    assert np.all(np.isfinite(np.asarray(t["tipover.tipover_min_deg"])[valid]))
    assert np.all(np.isnan(np.asarray(t["tipover.tipover_min_deg"])[~valid]))


def test_testbed_cases_build_with_a_fixed_number_of_transfers():
    from rcast_jax.scenarios import testbed, treads
    from rcast_jax.terramechanics import load_soil
    soil = load_soil("dry_sand")
    wheels = [w for _, w in treads.five_treads()]
    st = testbed.TestbedSettings(trials=2)
    counts = []
    for n_slips in (1, 2000):
        with count_compiles() as c, count_transfers() as t:
            cases, labels = testbed.make_cases([soil], wheels, [15.0, 30.0], np.linspace(0.0, 0.9, n_slips), st)
        counts.append((c["n"], t["n"]))
        assert len(labels) == 5 * 2 * n_slips * 2 and cases.slip.shape == (len(labels),)
    assert counts[0] == counts[1], counts


def test_testbed_cases_keep_the_order_and_the_soil_scatter():
    """The array-built cases equal a literal nested loop over soils x wheels x loads x slips x trials with one
    draw of 3 normal numbers per case (the definition in make_cases' docstring)."""
    from rcast_jax.scenarios import testbed, treads
    from rcast_jax.terramechanics import load_soil
    soils = [load_soil("dry_sand"), load_soil("clay")]
    wheels = [w for _, w in treads.five_treads()][:2]
    loads, slips = [15.0, 60.0], [-0.2, 0.3, 0.7]
    st = testbed.TestbedSettings(trials=3, variability=0.05, seed=4)
    cases, labels = testbed.make_cases(soils, wheels, loads, slips, st)
    rng = np.random.default_rng(4)
    k = 0
    for si, soil in enumerate(soils):
        for wi, wheel in enumerate(wheels):
            for load in loads:
                for slip in slips:
                    for trial in range(3):
                        e = rng.standard_normal(3) * 0.05
                        assert (labels.soil[k], labels.wheel[k], labels.load[k], labels.slip[k], labels.trial[k]) == \
                            (si, wi, load, slip, trial)
                        assert float(cases.soil.k_phi[k]) == pytest.approx(float(soil.k_phi) * (1 + e[0]), rel=1e-15)
                        assert float(cases.soil.friction_angle_deg[k]) == pytest.approx(
                            float(soil.friction_angle_deg) * (1 + e[2]), rel=1e-15)
                        assert float(cases.wheel.grouser_count[k]) == float(wheel.grouser_count)
                        k += 1


@pytest.mark.parametrize("mode", ["steady", "dynamic"])
def test_a_second_testbed_run_compiles_nothing(mode):
    """The testbed's jitted programs are built once per static configuration (issue 16, item 4): a second
    run of the same shapes, with another seed, triggers no XLA compilation."""
    from rcast_jax.scenarios import testbed
    from rcast_jax.terramechanics import ModelSpec, load_soil, make_wheel
    args = ([load_soil("dry_sand")], ["dry_sand"], [make_wheel(0.1, 0.05)], ["w"], [20.0], [0.1, 0.3], mode,
            ModelSpec())
    testbed.run(*args, settings=testbed.TestbedSettings(duration=0.05, average_time=0.02, seed=0))
    with count_compiles() as c:
        testbed.run(*args, settings=testbed.TestbedSettings(duration=0.05, average_time=0.02, seed=5))
    assert c["n"] == 0, c
