"""Loaders: real single-wheel measurements in ``shared/data`` -> :class:`~rcast_jax.wheeldata.format.WheelDataset`.

Two sources (see each folder's ``PROVENANCE.txt``):

* ``cmu-3d-terramechanics/`` -- CMU Robomechanics Lab single-wheel testbed (Pavlov & Johnson,
  github.com/robomechanics/3d-terramechanics @ 55a6e92): K10-mini wheel, smooth and grousered, one row
  per trial, 189 trials per wheel over slip ratio x slip angle. :func:`load_cmu`.
* ``roverdevkit-digitised/`` -- points digitised by the roverdevkit authors (Duke AMS Lab, @ 686b43d)
  from published figures: Ding et al. 2011, Wang & Han 2016, Hurrell et al. 2025. Secondary data
  ("digitised_approx"): sanity/validation anchors only. :func:`load_roverdevkit`.

:func:`convert` writes either as a standard-format CSV with provenance lines; :func:`default_paths`
says where the files are.
"""
from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from rcast_jax.core.errors import DataError
from rcast_jax.wheeldata.format import WheelDataset, write_csv

# ---------------------------------------------------------------------- CMU testbed constants
CMU_RADIUS_M = 0.058
"""K10-mini wheel radius [m] (set_rover_params.m, 'K10_mini_grouser' / 'K10_mini_smooth': r = .058)."""
CMU_WIDTH_M = 0.05
"""K10-mini wheel width [m] (set_rover_params.m: b = .05)."""
CMU_GROUSER_HEIGHT_M = {"grouser": 0.005, "smooth": 0.0}
"""Grouser height [m] (set_rover_params.m: h_g = 5/1000 grousered, 0 smooth)."""
CMU_WHEEL_IDS = {"grouser": "cmu_k10_grouser", "smooth": "cmu_k10_smooth"}
CMU_COLUMNS = {
    "beta": "beta",                          # slip angle [deg]
    "Vry": "Vry",                            # commanded rim speed [mm/s] (0,3,5,8,10,12,20,40,100)
    "trial_num": "trial_num",                # repetition index of (Vry, beta) on one test day
    "slip": "slip",                          # (avg_Vry - 10) / max(10, avg_Vry), carriage Vx = 10 mm/s
    "avg_Vx": "avg_Vx",                      # measured carriage speed [mm/s]
    "dp": "Fx_long_model(-avg_Fy)",          # longitudinal force, model frame [N], + forward
    "lat": "Fy_lat_model(avg_Fx)",           # lateral force, model frame [N]
    "load": "Fz_load_model(-avg_Fz)",        # vertical load [N], + (wheel pushed up by the soil)
    "sinkage": "sinkage_model(-avg_Z)",      # sinkage [mm], + down
}
_CMU_CROSSCHECK = {"dp": ("avg_Fy", -1.0), "lat": ("avg_Fx", 1.0), "load": ("avg_Fz", -1.0), "sinkage": ("avg_Z", -1.0)}

ROVERDEVKIT_SOURCES = ("ding2011", "wang_han_2016_kls1", "hurrell2025_rashid1")
"""Values of the ``source`` column of roverdevkit's single_wheel_experiments.csv (@ 686b43d)."""
ROVERDEVKIT_NO_TORQUE = ("hurrell2025_rashid1",)
"""Sources whose torque is not reported (validation_README.md: Hurrell 2025 "torque not reported")."""


def default_paths() -> dict[str, Path]:
    """Default locations of the measurement files.

    The root is ``$RCAST_SHARED_DATA`` if that variable is set, else ``<repo>/../shared/data`` with
    ``<repo> = Path(__file__).resolve().parents[2]``. Keys: ``root``, ``cmu_dir``, ``cmu_smooth``,
    ``cmu_grouser``, ``roverdevkit_dir``, ``roverdevkit``. The files need not exist.
    """
    env = os.environ.get("RCAST_SHARED_DATA")
    root = Path(env) if env else Path(__file__).resolve().parents[2].parent / "shared" / "data"
    cmu = root / "cmu-3d-terramechanics"
    rdk = root / "roverdevkit-digitised"
    return {
        "root": root,
        "cmu_dir": cmu,
        "cmu_smooth": cmu / "all_smooth_data.csv",
        "cmu_grouser": cmu / "all_grouser_data.csv",
        "roverdevkit_dir": rdk,
        "roverdevkit": rdk / "validation_single_wheel_experiments.csv",
    }


# ---------------------------------------------------------------------- helpers
def _read_table(path: Path, required: list[str]) -> tuple[list[str], list[dict[str, str]]]:
    if not path.is_file():
        raise DataError(path, "file not found")
    with open(path, newline="") as fh:
        reader = csv.DictReader(line for line in fh if not line.startswith("#") and line.strip())
        rows = list(reader)
        header = list(reader.fieldnames or [])
    for c in required:
        if c not in header:
            raise DataError(path, f"missing required column '{c}'", column=c)
    for r, row in enumerate(rows, start=1):
        if None in row or any(v is None for v in row.values()):
            raise DataError(path, "wrong number of fields", row=r)
    return header, rows


def _num(path: Path, rows: list[dict[str, str]], col: str, empty_ok: bool = False) -> np.ndarray:
    out = np.empty(len(rows))
    for r, row in enumerate(rows, start=1):
        t = row[col].strip()
        if t == "" and empty_ok:
            out[r - 1] = math.nan
            continue
        try:
            out[r - 1] = float(t)
        except ValueError:
            raise DataError(path, f"value {row[col]!r} is not a number", row=r, column=col) from None
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ---------------------------------------------------------------------- CMU
def load_cmu(path: str | Path, wheel: str, slip_angle_zero_only: bool = True,
             grouser_count: float | None = None) -> WheelDataset:
    """CMU Robomechanics single-wheel testbed trials (``all_smooth_data.csv`` / ``all_grouser_data.csv``).

    Source: ``shared/data/cmu-3d-terramechanics/PROVENANCE.txt`` -- github.com/robomechanics/
    3d-terramechanics @ 55a6e92 (C. Pavlov & A. M. Johnson, CMU), plain per-trial transcription of
    ``raw-data-processing/all_*_data.mat``. Wheel of the NASA K10-mini rover, r = 0.058 m, b = 0.05 m;
    ``wheel="grouser"``: grouser height 5 mm, ``"smooth"``: no grousers (``set_rover_params.m``).
    Carriage speed 10 mm/s, free-sinking under ~19-28 N dead weight; sand (see ``set_soil_params.m``).

    Columns (the authors' model frame, ``terramechanics/average_data_to_model.m``; each is checked
    against the raw sensor column it derives from):

    * ``drawbar_pull_N``  = ``Fx_long_model(-avg_Fy)`` [N], positive forward (driving at s > 0;
      at s = -1, locked wheel, about -39 N).
    * ``vertical_load_N`` = ``Fz_load_model(-avg_Fz)`` [N], the load measured in that trial.
    * ``sinkage_m``       = ``sinkage_model(-avg_Z)`` / 1000 [m], positive down. Zero reference: the
      authors' processing (``read_ft_speed_data.m``) sets the carriage height trace to
      ``Z - Z(1) + Z_zero`` with ``Z_zero = 31.5 mm`` ("sinkage of wheel at starting position") and
      corrects the testbed deflection; the model-comparison code (``generate_paper_plots.m``) compares
      ``-avg_Z`` [mm] directly with the model's sinkage. This loader keeps that column exactly as the
      authors' model code uses it (mm -> m only) and applies **no** further zero offset; whether
      ``Z_zero`` is the true sinkage at the start could only be checked against the raw logs (not copied).
    * ``torque_Nm`` = NaN: the CSV carries no wheel torque.
    * ``slip`` = ``slip`` = (avg_Vry - 10) / max(10, avg_Vry) from the *measured* rim speed (Vry = 0 ->
      -1), so repetitions of one set point differ by a few 1e-3; group with
      ``ds.groups(slip_step=0.05, load_step=None)`` (the load is measured per trial too). One exception,
      kept as its own level by that grouping and by the fitting's slip levels: at the grousered wheel's
      Vry = 12 mm/s one trial's rim ran at 12.0 mm/s (slip 0.168), the other two at 13.0 mm/s (0.230,
      0.232, as all three of the smooth wheel), and that trial pulls and sinks less.
    * ``trial`` = ``trial_num``: repetition index of that (Vry, beta) *on one test day*, so it is not
      unique within a slip level; ``record_index`` (extra) is the unique 0-based row of the source file.

    Extra columns: ``slip_angle_rad`` (``beta`` [deg] -> rad), ``lateral_force_N``
    (``Fy_lat_model(avg_Fx)`` [N], the authors' model-frame lateral force, sign as theirs),
    ``rim_speed_cmd_m_s`` (commanded ``Vry`` [mm/s] -> m/s), ``carriage_speed_m_s`` (measured ``avg_Vx``
    -> m/s), ``record_index``.

    Grouser count: **not stated** in PROVENANCE.txt nor in ``set_rover_params.m`` (which describes the
    grousers by height h_g = 5 mm and tip area ratio mu = 0.1 only), so the grousered wheel gets
    ``grouser_count = NaN`` (unknown) unless the caller passes ``grouser_count``; the smooth wheel gets 0.
    The source's raw rim-speed logs (not in ../shared/data) show a lug line at 22.8-22.9 rotation orders in
    every analysed grousered trial below 100 mm/s: 23 to 25 lugs, depending on the radius the rim speed is
    logged at (results/discovery/README.md, "The CMU lug count"; the folder names gr630/gr810 belong to the
    drive, most likely its gear ratios, not to a lug count).

    ``slip_angle_zero_only=True`` keeps the beta == 0 trials (straight driving) only.
    """
    path = Path(path)
    if wheel not in CMU_WHEEL_IDS:
        raise ValueError(f"wheel must be one of {sorted(CMU_WHEEL_IDS)}, got {wheel!r}")
    other = ({"grouser", "smooth"} - {wheel}).pop()
    if path.name == f"all_{other}_data.csv":
        raise ValueError(f"{path}: file name says the {other} wheel but wheel={wheel!r}")
    header, rows = _read_table(path, list(CMU_COLUMNS.values()))
    v = {k: _num(path, rows, c) for k, c in CMU_COLUMNS.items()}
    for k, (raw, sign) in _CMU_CROSSCHECK.items():  # derived model-frame columns vs raw sensor columns
        if raw in header:
            r = _num(path, rows, raw)
            bad = np.flatnonzero(np.abs(v[k] - sign * r) > 1e-9 * (1.0 + np.abs(r)))
            if len(bad):
                raise DataError(path, f"does not equal {'-' if sign < 0 else ''}{raw} ({v[k][bad[0]]!r} vs "
                                f"{r[bad[0]]!r}): not the authors' model-frame convention",
                                row=int(bad[0]) + 1, column=CMU_COLUMNS[k])
    record = np.arange(len(rows))
    keep = v["beta"] == 0.0 if slip_angle_zero_only else np.ones(len(rows), dtype=bool)
    if grouser_count is None:
        gcount = 0.0 if wheel == "smooth" else math.nan
    else:
        gcount = float(grouser_count)
    n = int(keep.sum())
    ds = WheelDataset(
        wheel_id=np.full(n, CMU_WHEEL_IDS[wheel]),
        radius_m=np.full(n, CMU_RADIUS_M),
        width_m=np.full(n, CMU_WIDTH_M),
        grouser_count=np.full(n, gcount),
        grouser_height_m=np.full(n, CMU_GROUSER_HEIGHT_M[wheel]),
        vertical_load_N=v["load"][keep],
        slip=v["slip"][keep],
        trial=v["trial_num"][keep],
        drawbar_pull_N=v["dp"][keep],
        torque_Nm=np.full(n, math.nan),
        sinkage_m=v["sinkage"][keep] / 1000.0,
        extra={
            "slip_angle_rad": np.deg2rad(v["beta"][keep]),
            "lateral_force_N": v["lat"][keep],
            "rim_speed_cmd_m_s": v["Vry"][keep] / 1000.0,
            "carriage_speed_m_s": v["avg_Vx"][keep] / 1000.0,
            "record_index": record[keep].astype(np.float64),
        },
        source=f"CMU robomechanics/3d-terramechanics @ 55a6e92, {wheel} wheel: {path}",
    )
    return ds


# ---------------------------------------------------------------------- roverdevkit
_RDK_COLUMNS = ["source", "case_id", "wheel_radius_m", "wheel_width_m", "grouser_height_m", "grouser_count",
                "soil_simulant", "vertical_load_n", "slip", "meas_drawbar_pull_n", "meas_sinkage_m",
                "meas_torque_nm", "citation"]
_RDK_EXTRA_STR = ("source", "case_id", "soil_simulant", "status", "citation", "notes")


def load_roverdevkit(path: str | Path, source: str | None = None) -> WheelDataset:
    """Digitised single-wheel points from roverdevkit's ``validation_single_wheel_experiments.csv``.

    Source: ``shared/data/roverdevkit-digitised/PROVENANCE.txt`` and ``validation_README.md`` --
    github.com/Autonomous-Mission-Systems-Lab/roverdevkit @ 686b43d. **Secondary data**: every row is
    ``digitised_approx``, traced by the repo authors from published figures (Ding et al. 2011 J.
    Terramech. 48(1), Fig. 8/9; Wang & Han 2016 J. Korean Geotech. Soc. 32(11), Fig. 14; Hurrell et al.
    2025 Space Sci. Rev. 221:37, Figs. 5/6): use as sanity/validation anchors, not for calibration.

    Units are already SI in the file (m, N, N m); mapping: ``wheel_radius_m`` -> radius_m,
    ``wheel_width_m`` -> width_m, ``grouser_count``, ``grouser_height_m``, ``vertical_load_n`` ->
    vertical_load_N, ``slip``, ``meas_drawbar_pull_n`` -> drawbar_pull_N (+ forward),
    ``meas_torque_nm`` -> torque_Nm, ``meas_sinkage_m`` -> sinkage_m (+ down). ``wheel_id`` = ``case_id``
    without its slip suffix ``_sNN`` (e.g. ``ding2011_lug10_w80``); ``trial`` = 0 (one digitised point
    per row).

    Torque: NaN where the field is empty and for every source in :data:`ROVERDEVKIT_NO_TORQUE`
    (validation_README.md: Hurrell 2025 "torque not reported"). Ding 2011's torque of exactly 0.0 at
    slip 0 is kept as digitised (the README does not call it unreported), although a driven wheel at
    zero slip against -6.5 N drawbar pull needs a positive torque -- treat that point with care.
    For Hurrell 2025 the drawbar pull is the digitised traction coefficient x 24.5 N (README).

    ``source``: keep one source only -- an exact value of the ``source`` column (see
    :data:`ROVERDEVKIT_SOURCES`) or a prefix matching one or more of them (``"wang_han"``); unknown
    values raise ValueError listing the available ones. Extra columns: ``source``, ``case_id``,
    ``soil_simulant``, ``status``, ``citation``, ``notes`` (str) and ``soil_shear_modulus_k_m`` [m].
    """
    path = Path(path)
    header, rows = _read_table(path, _RDK_COLUMNS)
    if source is not None:
        have = sorted({r["source"] for r in rows})
        pick = [s for s in have if s == source] or [s for s in have if s.startswith(source)]
        if not pick:
            raise ValueError(f"{path}: no rows with source {source!r}; available: {', '.join(have)}")
        rows = [r for r in rows if r["source"] in pick]
    srcs = np.array([r["source"] for r in rows], dtype=str)
    torque = _num(path, rows, "meas_torque_nm", empty_ok=True)
    torque[np.isin(srcs, ROVERDEVKIT_NO_TORQUE)] = math.nan
    wid = np.array([re.sub(r"_s\d+$", "", r["case_id"].strip()) for r in rows], dtype=str)
    extra: dict[str, Any] = {c: np.array([r[c] for r in rows], dtype=str) for c in _RDK_EXTRA_STR if c in header}
    if "soil_shear_modulus_k_m" in header:
        extra["soil_shear_modulus_k_m"] = _num(path, rows, "soil_shear_modulus_k_m", empty_ok=True)
    return WheelDataset(
        wheel_id=wid,
        radius_m=_num(path, rows, "wheel_radius_m"),
        width_m=_num(path, rows, "wheel_width_m"),
        grouser_count=_num(path, rows, "grouser_count", empty_ok=True),
        grouser_height_m=_num(path, rows, "grouser_height_m", empty_ok=True),
        vertical_load_N=_num(path, rows, "vertical_load_n"),
        slip=_num(path, rows, "slip"),
        trial=np.zeros(len(rows), dtype=np.int64),
        drawbar_pull_N=_num(path, rows, "meas_drawbar_pull_n", empty_ok=True),
        torque_Nm=torque,
        sinkage_m=_num(path, rows, "meas_sinkage_m", empty_ok=True),
        extra=extra,
        source="roverdevkit @ 686b43d digitised single-wheel points"
               + (f" (source={source})" if source else "") + f": {path}",
    )


# ---------------------------------------------------------------------- conversion
LOADERS = {"cmu": load_cmu, "roverdevkit": load_roverdevkit}


def convert(kind: str, src: str | Path, out: str | Path, **kw: Any) -> WheelDataset:
    """Load ``src`` with the loader for ``kind`` ("cmu" -> :func:`load_cmu`, "roverdevkit" ->
    :func:`load_roverdevkit`; ``kw`` go to it) and write the standard CSV ``out`` with provenance
    lines: loader, source file path and SHA-256, filters (``kw``), row count. Returns the dataset."""
    if kind not in LOADERS:
        raise ValueError(f"kind must be one of {sorted(LOADERS)}, got {kind!r}")
    src = Path(src)
    loader = LOADERS[kind]
    ds = loader(src, **kw)
    from rcast_jax import __version__

    meta = {
        "format": "rcast_jax.wheeldata standard single-wheel CSV v1",
        "package": f"rcast-jax {__version__}",
        "loader": f"rcast_jax.wheeldata.loaders.{loader.__name__}",
        "source_file": str(src.resolve()),
        "source_sha256": _sha256(src),
        "filters": json.dumps({k: v for k, v in kw.items()}, default=str),
        "source": ds.source,
        "rows": len(ds),
    }
    write_csv(out, ds, meta=meta)
    return ds
