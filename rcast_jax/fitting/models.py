"""Model predictions for fitting: y (R, 3) = drawbar pull, torque, sinkage per trial row.

Models are frozen (hashable) dataclasses, so the compiled fitting programs are cached across calls and
data sets of the same shape: ``model(phys, data, base) -> y`` with ``phys`` the free parameters
(physical units), ``base`` the soil holding every other parameter.

* :class:`SteadyModel`: the steady-state path at each trial's own measured load and slip;
* :class:`DynamicModel`: the differentiable MJX testbed rollout at each slip level (the level's first
  row gives the wheel; mean load and slip), gradients through the simulation (``jax.checkpoint`` per
  step); rows take their level's value.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from rcast_jax.fitting.data import FitData, Levels
from rcast_jax.terramechanics import ModelSpec, Soil, Wheel, steady_state


@dataclasses.dataclass(frozen=True)
class SteadyModel:
    spec: ModelSpec = ModelSpec()

    def __call__(self, phys: dict, data: FitData, base: Soil):
        soil = base.set(**phys)

        def row(r, b, gc, gh, w, s):
            f = steady_state(soil, Wheel(radius=r, width=b, grouser_count=gc, grouser_height=gh), w, s, 0.0,
                             self.spec)
            return jnp.stack([f.drawbar_pull, f.torque, f.sinkage])

        return data.per_row(jax.vmap(row)(*data.conditions()))


@dataclasses.dataclass(frozen=True)
class DynamicModel:
    spec: ModelSpec
    level_rows: tuple
    level_load: tuple
    level_slip: tuple
    duration: float = 3.0
    average_time: float = 1.0

    @staticmethod
    def for_levels(spec: ModelSpec, levels: Levels, data: FitData, **kw) -> "DynamicModel":
        import numpy as np
        lv = np.asarray(data.level)
        rows = tuple(int(np.argmax(lv == li)) for li in range(len(levels)))
        return DynamicModel(spec, rows, tuple(map(float, levels.load)), tuple(map(float, levels.slip)), **kw)

    def __call__(self, phys: dict, d: FitData, base: Soil):
        from rcast_jax.scenarios import testbed

        settings = testbed.TestbedSettings(duration=self.duration, average_time=self.average_time, trials=1)
        soil = base.set(**phys)
        idx = jnp.asarray(self.level_rows)
        n = len(self.level_rows)
        z = jnp.zeros(n)
        wheels = Wheel(radius=d.radius[idx], width=d.width[idx], grouser_count=d.grouser_count[idx],
                       grouser_height=d.grouser_height[idx], grouser_angle_deg=z, semi_spherical=z)
        soils = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + jnp.shape(x)), soil)
        cases = testbed.Case(soil=soils, wheel=wheels, load=jnp.asarray(self.level_load),
                             slip=jnp.asarray(self.level_slip))
        means = testbed.simulate_means(cases, self.spec, settings)  # (L, 5): DP, Fz, T, h, slip
        per_level = jnp.stack([means[:, 0], means[:, 2], means[:, 3]], axis=1)
        return per_level[d.level]
