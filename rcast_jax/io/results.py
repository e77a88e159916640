"""Every result file carries its provenance: package and library versions, config, seed, command, time.

CSV files start with ``# key: value`` comment lines (read them back with :func:`read_csv_rows` or any
reader that skips '#' lines); JSON files hold a ``provenance`` object; figures carry it in their
metadata. Files are written atomically (temporary file, then rename) so an interrupted run never
leaves a half-written result behind.
"""
from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import io
import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any, Iterable, Sequence


def _git_commit() -> str | None:
    try:
        here = Path(__file__).resolve().parents[2]
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        if out.returncode == 0:
            dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=5).stdout.strip()
            return out.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return None


def _jsonable(x: Any) -> Any:
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _jsonable(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    return x


def provenance(config: Any = None, settings: Any = None, seed: int | None = None, **extra) -> dict:
    """Versions, device, command line, time, and the config/settings that produced a result."""
    import jax
    import mujoco

    from rcast_jax import __version__

    try:
        device = str(jax.devices()[0].device_kind)
    except RuntimeError:  # pragma: no cover
        device = "unknown"
    out = {
        "package": "rcast-jax",
        "version": __version__,
        "git_commit": _git_commit(),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": " ".join([Path(sys.argv[0]).name] + sys.argv[1:]),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "mujoco": mujoco.__version__,
        "platform": platform.platform(),
        "device": device,
        "x64": bool(jax.config.jax_enable_x64),
        "seed": seed,
    }
    if config is not None:
        out["config"] = _jsonable(config)
    if settings is not None:
        out["settings"] = _jsonable(settings)
    out.update({k: _jsonable(v) for k, v in extra.items()})
    return out


def _atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_csv(path: str | Path, columns: Sequence[str], rows: Iterable[Sequence[Any]], meta: dict | None = None,
              float_format: str = "{:.10g}") -> Path:
    """CSV with '# key: value' provenance lines, then a header row and data rows."""
    path = Path(path)
    buf = io.StringIO()
    for k, v in (meta or {}).items():
        text = json.dumps(v) if not isinstance(v, str) else v
        buf.write(f"# {k}: {text}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([float_format.format(v) if isinstance(v, float) else v for v in row])
    _atomic_write(path, buf.getvalue())
    return path


def read_csv_rows(path: str | Path) -> tuple[list[str], list[dict[str, str]], dict[str, str]]:
    """(columns, rows as dicts of strings, provenance lines) of a CSV written by :func:`write_csv`."""
    meta: dict[str, str] = {}
    lines = []
    with open(path, newline="") as fh:
        for line in fh:
            if line.startswith("#"):
                key, _, val = line[1:].partition(":")
                meta[key.strip()] = val.strip()
            elif line.strip():
                lines.append(line)
    reader = csv.DictReader(lines)
    rows = list(reader)
    return list(reader.fieldnames or []), rows, meta


def write_json(path: str | Path, obj: Any, meta: dict | None = None) -> Path:
    path = Path(path)
    data = dict(_jsonable(obj))
    if meta is not None:
        data["provenance"] = meta
    _atomic_write(path, json.dumps(data, indent=2, allow_nan=True) + "\n")
    return path
