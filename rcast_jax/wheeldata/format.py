"""The standard single-wheel data format: one CSV row per trial, SI units.

File layout (written by :func:`write_csv`, read by :func:`read_csv`)::

    # key: value                      <- provenance lines (any line starting with '#' is a comment)
    wheel_id,radius_m,width_m,grouser_count,grouser_height_m,vertical_load_N,slip,trial,
        drawbar_pull_N,torque_Nm,sinkage_m[,extra...]     <- header (one line in the file)
    cmu_k10_smooth,0.058,0.05,0,0.0,20.1,-1.0,1,-38.8,,0.0503

Required columns, in this order (:data:`REQUIRED_COLUMNS`):

================= ======= ==========================================================================
column            unit    meaning / sign convention
================= ======= ==========================================================================
wheel_id          --      wheel (and test-series) name, non-empty string
radius_m          m       rim radius (without grousers), > 0
width_m           m       wheel width, > 0
grouser_count     --      number of grousers (lugs), integer >= 0; empty = unknown (NaN)
grouser_height_m  m       grouser height above the rim, >= 0; empty = unknown (NaN)
vertical_load_N   N       normal load carried by the wheel, > 0 (measured per trial where available)
slip              --      longitudinal slip ratio in [-1, 1): s = (r*omega - v) / max(r*omega, v);
                          s > 0 driving (wheel spins faster than it travels), s = -1 locked wheel
trial             --      integer trial index (repetition number; not necessarily unique per slip level)
drawbar_pull_N    N       net longitudinal force on the wheel, positive forward (in the travel direction)
torque_Nm         N m     driving torque about the axle, positive driving; empty = not measured (NaN)
sinkage_m         m       wheel sinkage below the undisturbed surface, positive down; empty = NaN
================= ======= ==========================================================================

Further columns (``slip_angle_rad``, ``lateral_force_N``, ``source``, ...) are *extra* columns: kept on
read (a column whose non-empty fields all parse as numbers becomes float64 with empty -> NaN, any
other column stays a str array) and written back on write.

Floats are written with ``repr`` (the shortest string that parses back to the same float64), so
``read_csv(write_csv(p, ds))`` reproduces every float bit for bit; NaN is written as an empty field.
"""
from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from rcast_jax.core.errors import DataError
from rcast_jax.core.smath import Z975

REQUIRED_COLUMNS: tuple[str, ...] = (
    "wheel_id", "radius_m", "width_m", "grouser_count", "grouser_height_m", "vertical_load_N", "slip",
    "trial", "drawbar_pull_N", "torque_Nm", "sinkage_m",
)
FLOAT_COLUMNS: tuple[str, ...] = tuple(c for c in REQUIRED_COLUMNS if c not in ("wheel_id", "trial"))
MEASURED_COLUMNS: tuple[str, ...] = ("drawbar_pull_N", "torque_Nm", "sinkage_m")
"""The measured quantities :meth:`WheelDataset.summary` reports statistics for."""
SLIP_RANGE = "[-1, 1)"

# Two-sided 95 % Student-t quantiles t_{0.975, dof} for dof = 1..30 (scipy.stats.t.ppf(0.975, dof), 6 d.p.).
_T975 = (
    12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912, 2.364624, 2.306004, 2.262157, 2.228139,
    2.200985, 2.178813, 2.160369, 2.144787, 2.131450, 2.119905, 2.109816, 2.100922, 2.093024, 2.085963,
    2.079614, 2.073873, 2.068658, 2.063899, 2.059539, 2.055529, 2.051831, 2.048407, 2.045230, 2.042272,
)


def t_quantile_975(dof: int) -> float:
    """Two-sided 95 % Student-t quantile ``t_{0.975}(dof)`` (numpy/stdlib only, no scipy).

    dof 1..30 from a table (6 decimals); above 30 the Cornish-Fisher expansion in 1/dof to 4th order
    (Abramowitz & Stegun 26.7.5), whose error is below 4e-8 there; tends to 1.959964 as dof -> inf.
    """
    dof = int(dof)
    if dof < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {dof}")
    if dof <= len(_T975):
        return _T975[dof - 1]
    x = Z975
    g1 = (x**3 + x) / 4.0
    g2 = (5 * x**5 + 16 * x**3 + 3 * x) / 96.0
    g3 = (3 * x**7 + 19 * x**5 + 17 * x**3 - 15 * x) / 384.0
    g4 = (79 * x**9 + 776 * x**7 + 1482 * x**5 - 1920 * x**3 - 945 * x) / 92160.0
    n = float(dof)
    return x + g1 / n + g2 / n**2 + g3 / n**3 + g4 / n**4


def _ro(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _round_step(x: float, step: float) -> float:
    """``x`` rounded to the nearest multiple of ``step``, as a clean float (0.15, not 0.15000000000000002)."""
    k = round(x / step)
    dec = max(0, -math.floor(math.log10(step)) + 3)
    v = round(k * step, dec)
    return 0.0 if v == 0 else v  # no -0.0 keys


@dataclasses.dataclass(frozen=True, eq=False)
class WheelDataset:
    """Single-wheel trials in the standard format: one array entry per trial (see the module docstring).

    All arrays have the same length and are read-only; ``wheel_id`` is a str array, ``trial`` int64,
    every other required column float64 (NaN = not measured / unknown). ``extra`` holds any further
    columns (float64 or str arrays), ``source`` says where the data came from (file, loader), ``meta``
    holds the provenance header lines of the file it was read from (``key -> value`` strings).

    Construction validates the values and raises :class:`~rcast_jax.core.errors.DataError` naming
    ``source``, the 1-based row and the column of the first bad value.
    """

    wheel_id: np.ndarray
    radius_m: np.ndarray
    width_m: np.ndarray
    grouser_count: np.ndarray
    grouser_height_m: np.ndarray
    vertical_load_N: np.ndarray
    slip: np.ndarray
    trial: np.ndarray
    drawbar_pull_N: np.ndarray
    torque_Nm: np.ndarray
    sinkage_m: np.ndarray
    extra: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    source: str = "<memory>"
    meta: dict[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        src = str(self.source)
        object.__setattr__(self, "source", src)
        cols: dict[str, np.ndarray] = {}
        cols["wheel_id"] = np.array(self.wheel_id, dtype=str).reshape(-1)
        for c in FLOAT_COLUMNS:
            cols[c] = np.array(getattr(self, c), dtype=np.float64).reshape(-1)
        trial = np.asarray(self.trial)
        if trial.dtype.kind == "f":
            bad = ~np.isfinite(trial) | (trial != np.round(trial))
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise DataError(src, f"trial {trial.reshape(-1)[i]!r} is not an integer", row=i + 1, column="trial")
        cols["trial"] = trial.astype(np.int64).reshape(-1)
        n = len(cols["wheel_id"])
        for c, a in cols.items():
            if len(a) != n:
                raise DataError(src, f"column has {len(a)} entries, expected {n} (length of wheel_id)", column=c)
        extra: dict[str, np.ndarray] = {}
        for k, v in dict(self.extra).items():
            k = str(k)
            if k in REQUIRED_COLUMNS:
                raise DataError(src, "extra column duplicates a required column", column=k)
            a = np.asarray(v)
            a = a.astype(np.float64) if a.dtype.kind in "biuf" else a.astype(str)
            a = a.reshape(-1).copy()
            if len(a) != n:
                raise DataError(src, f"extra column has {len(a)} entries, expected {n}", column=k)
            extra[k] = _ro(a)
        _validate(cols, src)
        for c, a in cols.items():
            object.__setattr__(self, c, _ro(a.copy()))
        object.__setattr__(self, "extra", extra)
        object.__setattr__(self, "meta", {str(k): str(v) for k, v in dict(self.meta).items()})

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def from_columns(cls, columns: Mapping[str, Any], source: str = "<memory>",
                     meta: Mapping[str, str] | None = None) -> "WheelDataset":
        """Build from a ``name -> values`` mapping holding every required column (plus extras).

        Scalars (and 0-d arrays) are broadcast to the length of the array-valued columns.
        """
        missing = [c for c in REQUIRED_COLUMNS if c not in columns]
        if missing:
            raise DataError(source, f"missing required column(s) {', '.join(missing)}", column=missing[0])
        lens = {len(np.asarray(v).reshape(-1)) for v in columns.values() if np.ndim(v) > 0}
        if len(lens) > 1:
            raise DataError(source, f"columns have different lengths {sorted(lens)}")
        n = lens.pop() if lens else 1

        def full(v):
            return np.full(n, v) if np.ndim(v) == 0 else v

        req = {c: full(columns[c]) for c in REQUIRED_COLUMNS}
        extra = {k: full(v) for k, v in columns.items() if k not in REQUIRED_COLUMNS}
        return cls(**req, extra=extra, source=source, meta=dict(meta or {}))

    # ------------------------------------------------------------------ access
    def __len__(self) -> int:
        return len(self.wheel_id)

    @property
    def columns(self) -> list[str]:
        """Required columns in order, then the extra columns in insertion order."""
        return list(REQUIRED_COLUMNS) + list(self.extra)

    def __getitem__(self, name: str) -> np.ndarray:
        """Any column (required or extra) by name."""
        if name in REQUIRED_COLUMNS:
            return getattr(self, name)
        if name in self.extra:
            return self.extra[name]
        raise KeyError(f"no column {name!r}; have {self.columns}")

    def to_columns(self) -> dict[str, np.ndarray]:
        """``name -> array`` for every column (required first, then extras)."""
        return {c: self[c] for c in self.columns}

    def select(self, mask: Any) -> "WheelDataset":
        """The trials picked by a boolean mask (length ``len(self)``) or an integer index array."""
        idx = np.asarray(mask)
        if idx.dtype == bool and idx.shape != (len(self),):
            raise ValueError(f"boolean mask has shape {idx.shape}, expected ({len(self)},)")
        return WheelDataset(**{c: getattr(self, c)[idx] for c in REQUIRED_COLUMNS},
                            extra={k: v[idx] for k, v in self.extra.items()}, source=self.source, meta=self.meta)

    # ------------------------------------------------------------------ slip levels and statistics
    def groups(self, slip_step: float = 1e-3, load_step: float | None = 0.1
               ) -> list[tuple[tuple[str, float | None, float], np.ndarray]]:
        """Trials grouped into slip levels: ``[(key, indices), ...]`` sorted by key.

        key = (wheel_id, vertical_load_N rounded to ``load_step`` [N], slip rounded to ``slip_step``);
        the defaults (0.1 N, 1e-3) group trials at nominal set points. For data with a *measured*
        per-trial load and slip (CMU testbed: the load varies 18-28 N, and slip by less than 0.01 between
        repetitions of one set point but for one trial that ran at another slip, see ``load_cmu``) pass
        ``load_step=None`` (key load is then ``None``: load not used) and a coarser ``slip_step`` such
        as 0.05. Levels follow the measured slip, not the commanded set point. ``indices`` is an int
        array into this dataset.
        """
        if not slip_step > 0:
            raise ValueError(f"slip_step must be > 0, got {slip_step}")
        if load_step is not None and not load_step > 0:
            raise ValueError(f"load_step must be > 0 or None, got {load_step}")
        buckets: dict[tuple, list[int]] = {}
        for i in range(len(self)):
            load = None if load_step is None else _round_step(float(self.vertical_load_N[i]), load_step)
            key = (str(self.wheel_id[i]), load, _round_step(float(self.slip[i]), slip_step))
            buckets.setdefault(key, []).append(i)
        return [(k, np.array(buckets[k], dtype=np.int64)) for k in sorted(buckets)]

    def summary(self, slip_step: float = 1e-3, load_step: float | None = 0.1) -> dict[str, np.ndarray]:
        """Per slip level (see :meth:`groups`, same arguments): trial statistics, as columns.

        Returns ``name -> array`` (one entry per slip level, in :meth:`groups` order):

        * ``wheel_id``, ``vertical_load_N`` (the key value; NaN if ``load_step`` is None), ``slip`` (key)
        * ``n_trials``, ``slip_mean``, ``vertical_load_mean_N``
        * for q in drawbar_pull_N, torque_Nm, sinkage_m (units of q): ``q_mean``, ``q_std`` (sample
          standard deviation, ddof = 1), ``q_n`` (number of non-NaN values) and ``q_ci95``: half-width
          of the two-sided 95 % confidence interval of the mean, ``t_{0.975}(n-1) * std / sqrt(n)``
          (Student t, :func:`t_quantile_975`). NaN values (not measured) are left out; std and ci95
          are NaN below 2 values, the mean is NaN with none.
        """
        groups = self.groups(slip_step=slip_step, load_step=load_step)
        out: dict[str, list] = {"wheel_id": [], "vertical_load_N": [], "slip": [], "n_trials": [],
                                "slip_mean": [], "vertical_load_mean_N": []}
        for q in MEASURED_COLUMNS:
            for s in ("mean", "std", "n", "ci95"):
                out[f"{q}_{s}"] = []
        for (wid, load, slip), idx in groups:
            out["wheel_id"].append(wid)
            out["vertical_load_N"].append(math.nan if load is None else load)
            out["slip"].append(slip)
            out["n_trials"].append(len(idx))
            out["slip_mean"].append(float(np.mean(self.slip[idx])))
            out["vertical_load_mean_N"].append(float(np.mean(self.vertical_load_N[idx])))
            for q in MEASURED_COLUMNS:
                v = getattr(self, q)[idx]
                v = v[~np.isnan(v)]
                n = len(v)
                mean = float(np.mean(v)) if n else math.nan
                std = float(np.std(v, ddof=1)) if n >= 2 else math.nan
                ci = t_quantile_975(n - 1) * std / math.sqrt(n) if n >= 2 else math.nan
                out[f"{q}_mean"].append(mean)
                out[f"{q}_std"].append(std)
                out[f"{q}_n"].append(n)
                out[f"{q}_ci95"].append(ci)
        res: dict[str, np.ndarray] = {}
        for k, v in out.items():
            if k == "wheel_id":
                res[k] = np.array(v, dtype=str)
            elif k == "n_trials" or k.endswith("_n"):
                res[k] = np.array(v, dtype=np.int64)
            else:
                res[k] = np.array(v, dtype=np.float64)
        return res


def concat(datasets: Sequence[WheelDataset], source: str | None = None) -> WheelDataset:
    """Trials of several datasets in one. An extra column missing from some of them is filled with NaN
    (float columns) or '' (str columns)."""
    if not datasets:
        raise ValueError("concat needs at least one dataset")
    names: dict[str, str] = {}
    for ds in datasets:
        for k, v in ds.extra.items():
            kind = "U" if v.dtype.kind == "U" else "f"
            names[k] = "U" if names.get(k, kind) == "U" or kind == "U" else "f"
    extra = {}
    for k, kind in names.items():
        parts = []
        for ds in datasets:
            if k in ds.extra:
                parts.append(ds.extra[k].astype(str) if kind == "U" else ds.extra[k])
            else:
                parts.append(np.full(len(ds), "" if kind == "U" else np.nan, dtype=str if kind == "U" else float))
        extra[k] = np.concatenate(parts)
    req = {c: np.concatenate([getattr(ds, c) for ds in datasets]) for c in REQUIRED_COLUMNS}
    return WheelDataset(**req, extra=extra, source=source or " + ".join(ds.source for ds in datasets))


# ---------------------------------------------------------------------- validation
def _first(bad: np.ndarray) -> int | None:
    i = np.flatnonzero(bad)
    return int(i[0]) if len(i) else None


def _validate(cols: Mapping[str, np.ndarray], src: str) -> None:
    """Raise DataError at the first bad value (rows 1-based)."""
    for i, w in enumerate(cols["wheel_id"]):
        if not str(w).strip():
            raise DataError(src, "wheel_id is empty", row=i + 1, column="wheel_id")
    for c in FLOAT_COLUMNS:
        a = cols[c]
        i = _first(np.isinf(a))
        if i is not None:
            raise DataError(src, f"value {a[i]!r} is not finite", row=i + 1, column=c)
    for c, unit in (("radius_m", "m"), ("width_m", "m"), ("vertical_load_N", "N")):
        a = cols[c]
        i = _first(~(a > 0))  # also catches NaN: geometry and load are required
        if i is not None:
            what = "missing" if np.isnan(a[i]) else f"{a[i]!r} is not positive"
            raise DataError(src, f"{c} {what}; allowed: > 0 [{unit}]", row=i + 1, column=c)
    for c, unit in (("grouser_count", "-"), ("grouser_height_m", "m")):
        a = cols[c]
        i = _first(a < 0)
        if i is not None:
            raise DataError(src, f"{c} {a[i]!r} is negative; allowed: >= 0 [{unit}] or empty (unknown)",
                            row=i + 1, column=c)
    g = cols["grouser_count"]
    i = _first(np.isfinite(g) & (g != np.round(g)))
    if i is not None:
        raise DataError(src, f"grouser_count {g[i]!r} is not a whole number", row=i + 1, column="grouser_count")
    s = cols["slip"]
    i = _first(~((s >= -1.0) & (s < 1.0)))
    if i is not None:
        raise DataError(src, f"slip {s[i]!r} is out of range; allowed: {SLIP_RANGE}", row=i + 1, column="slip")


# ---------------------------------------------------------------------- CSV
def _parse_float(text: str, src: str, row: int, column: str, line: int) -> float:
    t = text.strip()
    if t == "" or t.lower() == "nan":
        return math.nan
    try:
        return float(t)
    except ValueError:
        raise DataError(src, f"value {text!r} is not a number (file line {line})", row=row, column=column) from None


def read_csv(path: str | Path) -> WheelDataset:
    """Read a standard-format CSV (module docstring). '#' lines are provenance comments (-> ``meta``).

    Raises :class:`~rcast_jax.core.errors.DataError` naming the file, the 1-based data row (header and
    comment lines not counted) and the column, for: a missing required column, a non-numeric value, a
    slip outside [-1, 1), a non-positive radius/width/load, a negative grouser count/height, a
    non-integer trial, a row with the wrong number of fields.
    """
    path = Path(path)
    src = str(path)
    meta: dict[str, str] = {}
    lines: list[tuple[int, str]] = []
    with open(path, newline="") as fh:
        for lineno, line in enumerate(fh, start=1):
            if line.startswith("#"):
                key, _, val = line[1:].partition(":")
                meta[key.strip()] = val.strip()
            elif line.strip():
                lines.append((lineno, line))
    if not lines:
        raise DataError(src, "no header row (file is empty or only comments)")
    records = list(csv.reader([ln for _, ln in lines]))
    header = [h.strip() for h in records[0]]
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise DataError(src, "duplicate column name in header", column=dup[0])
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise DataError(src, f"missing required column '{missing[0]}'"
                        + (f" (also missing: {', '.join(missing[1:])})" if missing[1:] else "")
                        + f"; required columns: {', '.join(REQUIRED_COLUMNS)}", column=missing[0])
    body = records[1:]
    linenos = [ln for ln, _ in lines[1:]]
    if len(body) != len(linenos):  # a quoted field spanning lines: line numbers are approximate
        linenos = list(range(1, len(body) + 1))
    raw: dict[str, list[str]] = {h: [] for h in header}
    for r, (rec, ln) in enumerate(zip(body, linenos), start=1):
        if len(rec) != len(header):
            raise DataError(src, f"has {len(rec)} fields, header has {len(header)} (file line {ln})", row=r)
        for h, v in zip(header, rec):
            raw[h].append(v)
    cols: dict[str, Any] = {"wheel_id": np.array([v.strip() for v in raw["wheel_id"]], dtype=str)}
    for c in FLOAT_COLUMNS:
        cols[c] = np.array([_parse_float(v, src, r, c, ln) for r, (v, ln) in enumerate(zip(raw[c], linenos), 1)],
                           dtype=np.float64)
    trial = []
    for r, (v, ln) in enumerate(zip(raw["trial"], linenos), start=1):
        t = v.strip()
        try:
            trial.append(int(t))
        except ValueError:
            f = _parse_float(t, src, r, "trial", ln)
            if not (math.isfinite(f) and f == round(f)):
                raise DataError(src, f"trial {v!r} is not an integer (file line {ln})", row=r, column="trial") from None
            trial.append(int(f))
    cols["trial"] = np.array(trial, dtype=np.int64)
    extra: dict[str, np.ndarray] = {}
    for h in header:
        if h in REQUIRED_COLUMNS:
            continue
        vals = raw[h]
        try:
            extra[h] = np.array([math.nan if v.strip() == "" else float(v) for v in vals], dtype=np.float64)
        except ValueError:
            extra[h] = np.array(vals, dtype=str)
    return WheelDataset(**cols, extra=extra, source=src, meta=meta)


def _fmt(v: Any) -> Any:
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return "" if math.isnan(f) else repr(f)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.str_):
        return str(v)
    return v


def _rows(ds: WheelDataset) -> Iterable[list[Any]]:
    cols = [ds[c] for c in ds.columns]
    for i in range(len(ds)):
        yield [_fmt(a[i]) for a in cols]


def write_csv(path: str | Path, ds: WheelDataset, meta: Mapping[str, Any] | None = None) -> Path:
    """Write ``ds`` in the standard format with ``# key: value`` provenance lines from ``meta``
    (:func:`rcast_jax.io.results.write_csv`: atomic write). Floats are written repr-exact, NaN empty.

    ``meta`` defaults to ``{"format": ..., "source": ds.source}``; keys are written in order.
    """
    from rcast_jax.io.results import write_csv as _write

    for i, w in enumerate(ds.wheel_id):
        if str(w).startswith("#"):
            raise DataError(path, "wheel_id may not start with '#' (it would read back as a comment)",
                            row=i + 1, column="wheel_id")
    m: dict[str, Any] = {"format": "rcast_jax.wheeldata standard single-wheel CSV v1", "source": ds.source}
    m.update(dict(meta or {}))
    m = {str(k): (" ".join(v.splitlines()) if isinstance(v, str) else v) for k, v in m.items()}  # one line each
    # every float is pre-formatted to a repr string here, so write_csv's float_format is never applied
    return _write(path, ds.columns, _rows(ds), meta=m, float_format="{!r}")

