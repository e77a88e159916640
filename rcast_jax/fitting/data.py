"""Single-wheel data -> arrays for fitting: per-trial conditions, measurements, noise scales, slip levels.

Slip levels (the unit of "inside the 95 % interval" and of cross-validation): trials of the same wheel
whose loads lie within a factor 1.5 of each other and whose measured slips lie within 0.02 of their
neighbours (measured slips and loads scatter from trial to trial, e.g. CMU loads 19-28 N).

Noise scale per quantity (the residuals are divided by it): the pooled within-level standard deviation
of the trials, sqrt(mean of the per-level variances); with no repeated trials (digitised points) 5 % of
the quantity's range, stated in the fit report.
"""
from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from rcast_jax.core.errors import DataError
from rcast_jax.core.pytree import pytree_dataclass
from rcast_jax.wheeldata import MEASURED_COLUMNS, WheelDataset

LOAD_CLUSTER_RATIO = 1.5
SLIP_GAP = 0.02
NO_REPEAT_SCALE = 0.05  # fraction of the range used as noise scale without repeated trials
CONDITION_FIELDS = ("radius", "width", "grouser_count", "grouser_height", "load", "slip")  # what the model reads


@pytree_dataclass
class FitData:
    """Arrays of one data set (R rows = trials). Padding rows carry ``row_mask = 0``.

    Attributes:
      radius, width, grouser_count, grouser_height, load, slip: (R,) conditions per trial (SI).
      meas: (R, 3) measured drawbar pull [N], torque [N m], sinkage [m]; mask: (R, 3) 1 where measured.
      scale: (3,) noise scale per quantity; level: (R,) slip-level index; row_mask: (R,).
      unique, inverse: optional (U,) and (R,) int: the rows with distinct conditions and, per row, its distinct
        condition (trials that repeat a condition exactly: the model is evaluated U times, not R times; see
        :func:`distinct`). None: every row is evaluated.
    """

    radius: jnp.ndarray
    width: jnp.ndarray
    grouser_count: jnp.ndarray
    grouser_height: jnp.ndarray
    load: jnp.ndarray
    slip: jnp.ndarray
    meas: jnp.ndarray
    mask: jnp.ndarray
    scale: jnp.ndarray
    level: jnp.ndarray
    row_mask: jnp.ndarray
    unique: jnp.ndarray | None = None
    inverse: jnp.ndarray | None = None

    def conditions(self):
        """(radius, width, grouser_count, grouser_height, load, slip) of the rows the model must evaluate."""
        c = tuple(getattr(self, k) for k in CONDITION_FIELDS)
        return c if self.unique is None else tuple(x[self.unique] for x in c)

    def per_row(self, y):
        """Model output over :meth:`conditions` -> one entry per row."""
        return y if self.inverse is None else y[self.inverse]


@dataclasses.dataclass(frozen=True)
class Levels:
    """Slip levels: index per row and, per level, wheel id, mean load, mean slip, row count."""

    index: np.ndarray
    wheel_id: np.ndarray
    load: np.ndarray
    slip: np.ndarray
    count: np.ndarray
    group_of: np.ndarray  # (L,) index of the (wheel, load cluster) group the level belongs to

    def __len__(self):
        return len(self.wheel_id)


def slip_levels(ds: WheelDataset) -> Levels:
    index = np.full(len(ds), -1)
    info = []
    groups = []
    for wid in sorted(set(ds.wheel_id)):
        rows = np.flatnonzero(ds.wheel_id == wid)
        loads = ds.vertical_load_N[rows]
        order = np.argsort(loads)
        clusters, start = [], None
        for i in order:
            if start is None or loads[i] > LOAD_CLUSTER_RATIO * start:
                clusters.append([])
                start = loads[i]
            clusters[-1].append(rows[i])
        for cl in clusters:
            cl = np.asarray(cl)
            gidx = len(groups)
            groups.append((wid, float(np.mean(ds.vertical_load_N[cl]))))
            s = ds.slip[cl]
            o = np.argsort(s)
            cur = [cl[o[0]]]
            for a, b in zip(o[:-1], o[1:]):
                if s[b] - s[a] > SLIP_GAP:
                    info.append((wid, cur, gidx))
                    cur = []
                cur.append(cl[b])
            info.append((wid, cur, gidx))
    for li, (_, rows, _) in enumerate(info):
        index[np.asarray(rows)] = li
    return Levels(index=index, wheel_id=np.array([w for w, _, _ in info]),
                  load=np.array([np.mean(ds.vertical_load_N[r]) for _, r, _ in info]),
                  slip=np.array([np.mean(ds.slip[r]) for _, r, _ in info]),
                  count=np.array([len(r) for _, r, _ in info]), group_of=np.array([g for _, _, g in info]))


def noise_scales(ds: WheelDataset, levels: Levels) -> tuple[np.ndarray, list[str]]:
    scales, notes = [], []
    for q in MEASURED_COLUMNS:
        v = getattr(ds, q)
        var = []
        for li in range(len(levels)):
            x = v[levels.index == li]
            x = x[~np.isnan(x)]
            if len(x) >= 2:
                var.append(np.var(x, ddof=1))
        finite = v[~np.isnan(v)]
        if var and np.mean(var) > 0:
            scales.append(math.sqrt(float(np.mean(var))))
        elif len(finite):
            rng = float(np.ptp(finite)) or float(np.max(np.abs(finite))) or 1.0
            scales.append(NO_REPEAT_SCALE * rng)
            notes.append(f"{q}: no repeated trials; noise scale = {NO_REPEAT_SCALE:g} x range = {scales[-1]:.3g}")
        else:
            scales.append(1.0)
    return np.asarray(scales), notes


def prepare(ds: WheelDataset, grouser_count: float | None = None) -> tuple[FitData, Levels, list[str]]:
    """FitData of a data set; unknown grouser counts (NaN) need ``grouser_count``."""
    gc = np.array(ds.grouser_count, dtype=float)
    if np.any(np.isnan(gc)):
        if grouser_count is None:
            raise DataError(ds.source, "grouser count unknown (empty) for some rows; give it (--grouser-count)",
                            column="grouser_count")
        gc = np.where(np.isnan(gc), float(grouser_count), gc)
    gh = np.nan_to_num(np.array(ds.grouser_height_m, dtype=float))
    levels = slip_levels(ds)
    scale, notes = noise_scales(ds, levels)
    meas = np.stack([getattr(ds, q) for q in MEASURED_COLUMNS], axis=1)
    mask = ~np.isnan(meas)
    a = lambda x: jnp.asarray(np.asarray(x, dtype=float))  # noqa: E731
    fd = FitData(radius=a(ds.radius_m), width=a(ds.width_m), grouser_count=a(gc), grouser_height=a(gh),
                 load=a(ds.vertical_load_N), slip=a(ds.slip), meas=a(np.nan_to_num(meas)), mask=a(mask),
                 scale=a(scale), level=jnp.asarray(levels.index), row_mask=jnp.ones(len(ds)))
    return fd, levels, notes


def _conditions(fd: FitData) -> np.ndarray:
    return np.stack([np.asarray(getattr(fd, k)) for k in CONDITION_FIELDS], axis=1)


def n_distinct(fd: FitData) -> int:
    """How many rows of ``fd`` have distinct conditions (equal bit for bit: repeated trials)."""
    return len(np.unique(_conditions(fd), axis=0))


def distinct(fd: FitData, size: int | None = None) -> FitData:
    """``fd`` with ``unique`` / ``inverse`` set: rows whose six conditions are equal bit for bit share one
    model evaluation (exact: the same inputs give the same outputs). ``size`` pads ``unique`` (with its first
    entry) so that data sets with different numbers of distinct conditions stack into one batch."""
    _, first, inverse = np.unique(_conditions(fd), axis=0, return_index=True, return_inverse=True)
    size = len(first) if size is None else size
    if size < len(first):
        raise ValueError(f"{len(first)} distinct conditions do not fit in {size}")
    unique = np.concatenate([first, np.full(size - len(first), first[0])])
    return fd.replace(unique=jnp.asarray(unique, dtype=jnp.int32),
                      inverse=jnp.asarray(inverse.reshape(-1), dtype=jnp.int32))


def pad(fd: FitData, rows: int) -> FitData:
    """Pad to ``rows`` rows (masked), so that several data sets stack into one batch."""
    n = fd.radius.shape[0]
    if n > rows:
        raise ValueError(f"cannot pad {n} rows to {rows}")
    def p(x, fill):
        widths = [(0, rows - n)] + [(0, 0)] * (x.ndim - 1)
        return jnp.pad(x, widths, constant_values=fill)
    return FitData(radius=p(fd.radius, 0.1), width=p(fd.width, 0.05), grouser_count=p(fd.grouser_count, 0.0),
                   grouser_height=p(fd.grouser_height, 0.0), load=p(fd.load, 10.0), slip=p(fd.slip, 0.0),
                   meas=p(fd.meas, 0.0), mask=p(fd.mask, 0.0), scale=fd.scale, level=p(fd.level, 0),
                   row_mask=p(fd.row_mask, 0.0))
