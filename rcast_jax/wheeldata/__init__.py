"""Layer 0.5: the standard single-wheel data format and loaders for real measurements.

:mod:`rcast_jax.wheeldata.format` defines the CSV format (one row per trial, SI units) and
:class:`WheelDataset`; :mod:`rcast_jax.wheeldata.loaders` converts the measurements in
``../shared/data`` (CMU 3d-terramechanics testbed, roverdevkit digitised points) into it. numpy only.
"""
from rcast_jax.wheeldata.format import (
    MEASURED_COLUMNS,
    REQUIRED_COLUMNS,
    WheelDataset,
    concat,
    read_csv,
    t_quantile_975,
    write_csv,
)
from rcast_jax.wheeldata.loaders import convert, default_paths, load_cmu, load_roverdevkit

__all__ = [
    "MEASURED_COLUMNS", "REQUIRED_COLUMNS", "WheelDataset", "concat", "convert", "default_paths",
    "load_cmu", "load_roverdevkit", "read_csv", "t_quantile_975", "write_csv",
]
