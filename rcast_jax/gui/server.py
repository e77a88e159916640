"""``rcast gui``: a local web front end on the standard library (``http.server``, ``json``, ``threading``).

The page (``static/index.html``, vanilla JavaScript, inline SVG plots) talks to a small JSON API:

    GET    /api/options                 chassis configs, soils, scenarios (with their Param specs), effects, treads
    GET    /api/chassis/<name>          a library chassis: editable fields and its TOML text
    POST   /api/chassis/check           {chassis, overrides} -> fields of the validated config (or a readable error)
    POST   /api/soil/check              {soil} -> parameters of the validated soil (library or uploaded fit.json)
    POST   /api/runs                    {kind: "scenario" | "testbed", ...} -> {id}; validated now, run in the background
    GET    /api/runs                    summaries of all runs (queued, running, finished), newest first
    GET    /api/runs/<id>               one run: status, progress, inputs, result
    DELETE /api/runs/<id>               forget a finished run (removes its JSON file)
    GET    /api/runs/<id>/<file>        downloads: results.csv, results.json, inputs.json, config.toml, soil.toml

Physics comes only from the library (the scenario registry, ``scenarios.testbed``, ``chassis.families``,
``terramechanics.params``): no second implementation. One background worker thread runs the jobs one at
a time (a queue holds the rest); the page polls ``GET /api/runs/<id>`` for progress. Bad input gives a
JSON ``{"error": "<ConfigError text>"}`` with status 400; any other failure is logged with its traceback
to the server log only and reported as a one-line message. Each finished run is saved as
``<runs_dir>/<id>.json`` (default ``~/.rcast/gui_runs``) and listed again after a restart.
"""
from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import io
import json
import logging
import math
import os
import queue
import re
import threading
import time
import tomllib
import uuid
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any, Callable
from urllib.parse import urlparse

import numpy as np

from rcast_jax.chassis.tomlio import to_toml
from rcast_jax.chassis.tomlio import toml_value as _toml_value
from rcast_jax.core.errors import ConfigError, DataError

log = logging.getLogger("rcast_jax.gui")

STATIC_DIR = Path(__file__).parent / "static"
DEFAULT_RUNS_DIR = Path("~/.rcast/gui_runs")
MAX_BODY = 8 * 2 ** 20  # [bytes] largest accepted request (uploaded TOML / fit.json)
MAX_SLIPS = 200
RUN_ID = re.compile(r"^[0-9]{8}-[0-9]{6}-[0-9a-f]{6}$")
CONTENT_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                 ".css": "text/css; charset=utf-8", ".png": "image/png", ".svg": "image/svg+xml",
                 ".ico": "image/x-icon"}

class HttpError(Exception):
    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


# ------------------------------------------------------------------------------------------ JSON helpers
def jsonable(x: Any) -> Any:
    """Plain JSON values; NaN and infinities become null (the browser's JSON.parse rejects NaN)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    if hasattr(x, "shape") and hasattr(x, "dtype"):  # jax arrays
        return jsonable(np.asarray(x))
    if isinstance(x, Path):
        return str(x)
    if x is None or isinstance(x, str):
        return x
    return str(x)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _number(value: Any, source: str, key: str, allowed: str = "a number") -> float:
    """A finite float from a form value (number or text), else a ConfigError naming the key."""
    if isinstance(value, bool):
        raise ConfigError(source, key, f"= {value!r} is not a number", allowed)
    if isinstance(value, str):
        text = value.strip()
        try:
            v = float(text)
        except ValueError:
            raise ConfigError(source, key, f"= {value!r} is not a number", allowed) from None
    elif isinstance(value, (int, float)):
        v = float(value)
    else:
        raise ConfigError(source, key, f"= {value!r} is not a number", allowed)
    if not math.isfinite(v):
        raise ConfigError(source, key, f"= {value!r} is not finite", allowed)
    return v


def _basename(name: Any, default: str) -> str:
    n = Path(str(name or "")).name.strip()
    n = re.sub(r"[^\w.\- ]", "_", n)[:80]
    return n or default


# ------------------------------------------------------------------------------------------ chassis
# Editable chassis fields of the form, per family: (config field, TOML key, kind, unit, doc);
# ``kind``: number | int | point (x, z). A family without an entry gets its numeric config fields, unmapped.
_WHEELS = (
    ("wheel_radius", "wheels.radius", "number", "m", "wheel radius"),
    ("wheel_width", "wheels.width", "number", "m", "wheel width"),
    ("wheel_mass", "wheels.mass", "number", "kg", "mass of each wheel"),
    ("grousers", "wheels.grousers", "int", "-", "grouser count (0 = smooth)"),
    ("grouser_height", "wheels.grouser_height", "number", "m", "grouser height"),
    ("track", "track", "number", "m", "distance between the two wheel planes"),
)
FAMILY_FIELDS = {
    "rocker_bogie": _WHEELS + (
        ("rear_wheel", "rocker.rear_wheel", "point", "m", "rear wheel centre (x, z), rover frame"),
        ("bogie_pivot", "rocker.bogie_pivot", "point", "m", "bogie pivot B (x, z), rover frame"),
        ("middle_wheel", "bogie.middle_wheel", "point", "m", "middle wheel centre (x, z), relative to B"),
        ("front_wheel", "bogie.front_wheel", "point", "m", "front wheel centre (x, z), relative to B"),
        ("body_mass", "body.mass", "number", "kg", "body mass"),
        ("rocker_mass", "rocker.mass", "number", "kg", "mass of each rocker"),
        ("bogie_mass", "bogie.mass", "number", "kg", "mass of each bogie"),
    ),
    "three_bogie": _WHEELS + (
        ("side_pivot", "side_bogie.pivot", "point", "m", "side-bogie pivot (x, z), rover frame"),
        ("front_leg", "side_bogie.front_leg", "point", "m", "front leg top (x, z), relative to the pivot"),
        ("middle_leg", "side_bogie.middle_leg", "point", "m", "middle leg top (x, z), relative to the pivot"),
        ("rear_pivot", "rear_bogie.pivot", "point", "m", "rear-bogie roll pivot (x, z), rover frame"),
        ("rear_leg", "rear_bogie.leg", "point", "m", "rear leg tops (x, z), relative to the rear pivot"),
        ("leg_length", "legs.length", "number", "m", "wheel centre below the walking hinge"),
        ("walking_angle_deg", "legs.walking_angle_deg", "number", "deg", "nominal walking angle"),
        ("knee_stiffness", "legs.knee_stiffness", "number", "N m/rad", "knee torsion spring"),
        ("body_mass", "body.mass", "number", "kg", "body mass"),
        ("side_mass", "side_bogie.mass", "number", "kg", "mass of each side bogie"),
        ("rear_mass", "rear_bogie.mass", "number", "kg", "rear bogie mass"),
        ("leg_mass", "legs.mass", "number", "kg", "mass of each leg"),
    ),
}


def field_specs(cfg) -> tuple:
    """The editable fields of a chassis config (its family's list, else its numeric fields)."""
    if cfg.family in FAMILY_FIELDS:
        return tuple(f for f in FAMILY_FIELDS[cfg.family] if hasattr(cfg, f[0]))
    out = []
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if f.name in ("source", "name") or isinstance(v, bool):
            continue
        if isinstance(v, int):
            out.append((f.name, None, "int", "", f.name))
        elif isinstance(v, float):
            out.append((f.name, None, "number", "", f.name))
        elif isinstance(v, tuple) and len(v) == 2 and all(isinstance(x, (int, float)) for x in v):
            out.append((f.name, None, "point", "", f.name))
    return tuple(out)


def chassis_form(cfg) -> dict:
    """Field specs and current values of a config, for the page's form."""
    specs = field_specs(cfg)
    return {"field_specs": [{"name": n, "key": k, "kind": kind, "unit": u, "doc": d} for n, k, kind, u, d in specs],
            "fields": {n: (list(getattr(cfg, n)) if kind == "point" else getattr(cfg, n))
                       for n, _k, kind, _u, _d in specs},
            "name": cfg.name, "family": cfg.family, "total_mass_kg": float(cfg.total_mass)}


def chassis_names() -> list[str]:
    from rcast_jax.chassis import families
    return sorted(p.stem for p in (families.config_dir() / "chassis").glob("*.toml"))


@dataclasses.dataclass
class Chassis:
    """A validated chassis config with the TOML data it came from (overrides applied) and its origin."""

    cfg: Any
    data: dict
    origin: str
    text: str  # TOML text that reproduces ``cfg`` with the CLI
    overrides: dict = dataclasses.field(default_factory=dict)


def resolve_chassis(spec: Any) -> Chassis:
    """A validated chassis from ``{"name": <configs/chassis name>}`` or ``{"toml": text, "filename": f}``."""
    from rcast_jax.chassis import families
    from rcast_jax.core.tomlcfg import table_from_dict

    if not isinstance(spec, dict):
        spec = {"name": spec or "rb_val"}
    if spec.get("toml") is not None:
        source = _basename(spec.get("filename"), "uploaded.toml")
        origin = f"upload: {source}"
        text = spec["toml"]
        if not isinstance(text, str):
            raise ConfigError(source, None, "is not a text file")
    else:
        name = str(spec.get("name") or "rb_val")
        known = chassis_names()
        if name not in known:
            raise ConfigError("chassis", None, f"'{name}' is not a chassis config", "one of " + ", ".join(known))
        path = families.resolve_chassis_path(name)
        source, origin, text = str(path), f"configs/chassis/{name}.toml", path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(source, None, f"is not valid TOML ({exc})") from None
    cfg = families.from_table(table_from_dict(data, source=source))  # the CLI's reader: same checks, same errors
    return Chassis(cfg, data, origin, text)


def parse_overrides(cfg, raw: Any, source: str = "chassis overrides") -> dict:
    """Typed chassis overrides from the form (values may be text); unknown fields are errors."""
    if raw in (None, ""):
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(source, None, "is not an object of field: value")
    specs = {f[0]: f for f in field_specs(cfg)}
    out = {}
    for key, value in raw.items():
        if key not in specs:
            raise ConfigError(source, key, "is not an editable chassis field", ", ".join(specs))
        _name, toml_key, kind, unit, _doc = specs[key]
        label = toml_key or key
        if kind == "point":
            if not isinstance(value, (list, tuple)) or len(value) != 2:
                raise ConfigError(source, label, f"= {value!r} is not a point (x, z)", f"two numbers [{unit}]")
            out[key] = tuple(_number(v, source, label, f"a number [{unit}]") for v in value)
        elif kind == "int":
            v = _number(value, source, label, "an integer")
            if v != int(v):
                raise ConfigError(source, label, f"= {value!r} is not an integer", "an integer")
            out[key] = int(v)
        else:
            out[key] = _number(value, source, label, f"a number [{unit}]")
    return out


def apply_overrides(ch: Chassis, overrides: dict, source: str = "chassis overrides") -> Chassis:
    """The chassis with form overrides applied.

    Where the family's fields map to TOML keys, the overrides are written into the config's TOML data and
    read back with the CLI's reader (its range checks and errors, named by TOML key; derived defaults such
    as the body size follow the new geometry, as for a file); the config equals ``cfg.replace(**overrides)``
    up to those derived defaults, and the TOML text reproduces it with the CLI. Otherwise
    ``cfg.replace(**overrides)`` (re-validated by the family) is used.
    """
    import copy

    from rcast_jax.chassis import families
    from rcast_jax.core.tomlcfg import table_from_dict

    if not overrides:
        return ch
    specs = {f[0]: f for f in field_specs(ch.cfg)}
    if all(specs[k][1] for k in overrides):
        data = copy.deepcopy(ch.data)
        data.setdefault("name", ch.cfg.name)  # keep the name a file without one got from its file name
        for k, v in overrides.items():
            *path, leaf = specs[k][1].split(".")
            d = data
            for p in path:
                d = d.setdefault(p, {})
            d[leaf] = list(v) if isinstance(v, tuple) else v
        cfg = families.from_table(table_from_dict(data, source))
        changes = ", ".join(f"{specs[k][1]} = {_toml_value(list(v) if isinstance(v, tuple) else v)}"
                            for k, v in overrides.items())
        header = f"Chassis '{cfg.name}': {ch.origin} with GUI overrides ({changes}). SI units."
        return Chassis(cfg, data, ch.origin, to_toml(data, header), overrides)
    cfg = ch.cfg.replace(**overrides, source=source)
    return Chassis(cfg, ch.data, ch.origin, "", overrides)  # no TOML mapping for this family's fields


# ------------------------------------------------------------------------------------------ soil
def soil_from_fit_json(text: Any, filename: str):
    """The fitted soil of a ``fit.json`` (from ``rcast fit-soil``): its ``params`` hold the soil keys."""
    from rcast_jax.terramechanics.params import BASE_NAMES, soil_from_dict

    if not isinstance(text, str):
        raise ConfigError(filename, None, "is not a text file")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(filename, None, f"is not valid JSON ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("params"), dict):
        raise ConfigError(filename, "params", "is missing (a fit.json from 'rcast fit-soil' holds the fitted soil "
                          "under 'params')", "an object of soil keys")
    params = dict(data["params"])
    base = {k: params.pop(k) for k in BASE_NAMES if k in params}
    if "gravity" in params:
        base["gravity"] = params.pop("gravity")
    stem = Path(filename).stem
    name = "fitted_soil" if stem in ("", "fit") else stem
    return soil_from_dict({**base, "source": "fit.json upload", "name": name, "effects": params}, source=filename)


def parse_soil_overrides(raw: Any, source: str = "soil overrides") -> dict:
    """``k_phi=1.2e6, cohesion=800`` (text, commas or new lines) or a dict -> {key: float}."""
    if raw in (None, "", {}):
        return {}
    out = {}
    if isinstance(raw, dict):
        items = list(raw.items())
    elif isinstance(raw, str):
        items = []
        for part in re.split(r"[,\n;]+", raw):
            if not part.strip():
                continue
            key, sep, val = part.partition("=")
            if not sep:
                raise ConfigError(source, part.strip(), "is not KEY=VALUE", "e.g. k_phi=1.2e6")
            items.append((key.strip(), val))
    else:
        raise ConfigError(source, None, "is not a list of KEY=VALUE")
    for key, val in items:
        out[str(key)] = _number(val, source, str(key))
    return out


def resolve_soil(spec: Any):
    """(soil, info) from ``{"name": <library soil>}``, ``{"fit_json": text, "filename": f}`` (a fit.json) or
    ``{"soil_toml": text, "filename": f}`` (a soil file), plus optional ``"overrides"`` (``with_overrides``)."""
    from rcast_jax.terramechanics import load_soil, soil_names
    from rcast_jax.terramechanics.params import with_overrides

    if not isinstance(spec, dict):
        spec = {"name": spec}
    if spec.get("soil_toml") is not None:  # a soil file in the configs/soils format
        from rcast_jax.core.tomlcfg import table_from_dict
        from rcast_jax.terramechanics.params import soil_from_table
        filename = _basename(spec.get("filename"), "soil.toml")
        if not isinstance(spec["soil_toml"], str):
            raise ConfigError(filename, None, "is not a text file")
        try:
            data = tomllib.loads(spec["soil_toml"])
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(filename, None, f"is not valid TOML ({exc})") from None
        soil = soil_from_table(table_from_dict(data, filename))
        origin = f"soil TOML upload: {filename}"
    elif spec.get("fit_json") is not None:
        filename = _basename(spec.get("filename"), "fit.json")
        soil = soil_from_fit_json(spec["fit_json"], filename)
        origin = f"fit.json upload: {filename}"
    else:
        name = spec.get("name")
        known = soil_names()
        if name not in known:
            raise ConfigError("soil", None, f"{name!r} is not a library soil", "one of " + ", ".join(known))
        soil = load_soil(name)
        origin = f"configs/soils/{name}.toml"
    overrides = parse_soil_overrides(spec.get("overrides"))
    if overrides:
        soil = with_overrides(soil, overrides, source="soil overrides")
    return soil, {"name": soil.name, "origin": origin, "overrides": overrides, "params": soil.as_dict()}


def soil_to_toml(info: dict) -> str:
    """A soil file (``configs/soils`` format, loadable with ``load_soil``) of the soil a run used."""
    from rcast_jax.terramechanics.params import BASE_NAMES
    p = info["params"]
    data = {"name": info["name"], "source": f"rcast gui ({info['origin']})"}
    data.update({k: float(p[k]) for k in BASE_NAMES})
    data["gravity"] = float(p.get("gravity", 9.81))
    data["effects"] = {k: float(v) for k, v in p.items() if k not in BASE_NAMES and k != "gravity"}
    return to_toml(data, header=f"Soil '{info['name']}' as used by an rcast gui run. SI units.")


# ------------------------------------------------------------------------------------------ jobs
@dataclasses.dataclass
class Job:
    """A validated run: what to call (library functions only) and the description of its inputs."""

    kind: str
    title: str
    inputs: dict
    call: Callable  # (progress) -> (metrics, series, frames, flag)
    chassis_toml: str | None = None
    soil_toml: str | None = None


def scenario_job(payload: dict) -> Job:
    from rcast_jax.scenarios import registry

    name = payload.get("scenario")
    if name not in registry.names():
        raise ConfigError("scenario", None, f"{name!r} is not a known scenario", ", ".join(registry.names()))
    sc = registry.get(name)
    ch = resolve_chassis(payload.get("chassis"))
    ch = apply_overrides(ch, parse_overrides(ch.cfg, payload.get("overrides")))
    cfg = ch.cfg
    params = sc.validate(payload.get("params") or {}, source="scenario parameters")
    soil, soil_info = (None, None)
    if sc.needs_soil:
        if not payload.get("soil"):
            raise ConfigError("soil", None, f"is required by scenario '{sc.name}'", "a library soil or a fit.json")
        soil, soil_info = resolve_soil(payload["soil"])

    def call(progress):
        res = sc.run(cfg, soil, params, progress)
        return res.metrics, res.series, res.frames, res.flag

    inputs = {"kind": "scenario", "scenario": sc.name, "scenario_title": sc.title,
              "chassis": {"name": cfg.name, "family": cfg.family, "origin": ch.origin, "overrides": ch.overrides,
                          "toml": ch.data},
              "soil": soil_info, "params": params}
    title = f"{sc.title}: {cfg.name}" + (f" on {soil.name}" if soil is not None else "")
    return Job("scenario", title, inputs, call, chassis_toml=ch.text or None,
               soil_toml=soil_to_toml(soil_info) if soil_info else None)


def parse_slips(raw: Any, source: str = "testbed") -> list[float]:
    """Slips in [-1, 1) (the CLI's ``--slips`` range) from text ``0.1, 0.2`` or a list; sorted."""
    if isinstance(raw, str):
        items = [s for s in re.split(r"[,\s;]+", raw) if s.strip()]
    elif isinstance(raw, (list, tuple)):
        items = list(raw)
    else:
        raise ConfigError(source, "slips", f"= {raw!r} is not a list of numbers", "slips in [-1, 1)")
    if not items:
        raise ConfigError(source, "slips", "is empty", "one or more slips in [-1, 1)")
    if len(items) > MAX_SLIPS:
        raise ConfigError(source, "slips", f"has {len(items)} values", f"at most {MAX_SLIPS}")
    vals = [_number(v, source, "slips", "slips in [-1, 1)") for v in items]
    for v in vals:
        if not -1.0 <= v < 1.0:
            raise ConfigError(source, "slips", f"= {v:g} is out of range", "[-1, 1)")
    return sorted(vals)


def resolve_wheel(spec: Any):
    """(wheel_id, Wheel, description) of one of the five treads or a custom wheel (``make_wheel``)."""
    from rcast_jax.scenarios import treads
    from rcast_jax.terramechanics import make_wheel

    if not isinstance(spec, dict):
        spec = {"id": spec}
    tid = spec.get("id") or "g9_straight"
    five = dict(treads.five_treads())
    if tid == "custom":
        src = "custom wheel"
        num = lambda k, d=None: _number(spec.get(k, d), src, k)  # noqa: E731
        wheel = make_wheel(num("radius"), num("width"), num("grouser_count", 0), num("grouser_height", 0.0),
                           num("grouser_angle_deg", 0.0), str(spec.get("rim_profile") or "cylindrical"), source=src)
        gc = float(wheel.grouser_count)
        tid = f"custom_r{float(wheel.radius):g}_b{float(wheel.width):g}_g{gc:g}"
    elif tid in five:
        wheel = five[tid]
    else:
        raise ConfigError("tread", None, f"{tid!r} is not a tread", ", ".join(list(five) + ["custom"]))
    return tid, wheel, wheel_dict(wheel)


def wheel_dict(w) -> dict:
    return {"radius_m": float(w.radius), "width_m": float(w.width), "grouser_count": float(w.grouser_count),
            "grouser_height_m": float(w.grouser_height), "grouser_angle_deg": float(w.grouser_angle_deg),
            "rim_profile": w.rim_profile}


def testbed_job(payload: dict) -> Job:
    from rcast_jax.scenarios import testbed
    from rcast_jax.terramechanics import ModelSpec
    from rcast_jax.terramechanics.effects import check_names

    src = "testbed"
    soil, soil_info = resolve_soil(payload.get("soil"))
    wid, wheel, wdesc = resolve_wheel(payload.get("tread"))
    load = _number(payload.get("load_N", 50.0), src, "load_N", "> 0 [N]")
    if not load > 0:
        raise ConfigError(src, "load_N", f"= {load:g} is out of range", "> 0 [N]")
    slips = parse_slips(payload.get("slips", "0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7"), src)
    effects_raw = payload.get("effects") or []
    if isinstance(effects_raw, str):
        effects_raw = [e.strip() for e in effects_raw.split(",") if e.strip()]
    effects = check_names(list(effects_raw), source="effects")
    mode = payload.get("mode") or "steady"
    if mode not in ("steady", "dynamic"):
        raise ConfigError(src, "mode", f"= {mode!r} is not allowed", "'steady' or 'dynamic'")
    spec = ModelSpec(effects=tuple(effects))
    settings = testbed.TestbedSettings(trials=1, variability=0.0)

    def call(progress):
        ds = testbed.run(soils=[soil], soil_names=[soil.name], wheels=[wheel], wheel_ids=[wid], loads=[load],
                         slips=slips, mode=mode, spec=spec, settings=settings, progress=progress)
        dp, tq, zs = (np.asarray(ds.drawbar_pull_N), np.asarray(ds.torque_Nm), np.asarray(ds.sinkage_m))
        i = int(np.nanargmax(dp))
        metrics = {"max_drawbar_pull_N": float(dp[i]), "slip_at_max_drawbar_pull": float(ds.slip[i]),
                   "max_torque_Nm": float(np.nanmax(tq)), "max_sinkage_m": float(np.nanmax(zs))}
        series = {"t": np.asarray(ds.slip), "slip": np.asarray(ds.slip), "drawbar_pull_N": dp, "torque_Nm": tq,
                  "sinkage_m": zs}
        flag = None if np.all(np.isfinite(dp)) else "non-finite drawbar pull at some slips"
        return metrics, series, None, flag

    inputs = {"kind": "testbed", "soil": soil_info, "tread": {"id": wid, **wdesc}, "load_N": load, "slips": slips,
              "effects": list(effects), "mode": mode,
              "settings": dataclasses.asdict(settings)}
    title = f"Testbed: {wid} on {soil.name}, W = {load:g} N ({mode}, {'+'.join(effects) or 'base'})"
    return Job("testbed", title, inputs, call, soil_toml=soil_to_toml(soil_info))


def make_job(payload: Any) -> Job:
    if not isinstance(payload, dict):
        raise ConfigError("request", None, "is not a JSON object")
    kind = payload.get("kind", "scenario")
    if kind == "scenario":
        return scenario_job(payload)
    if kind == "testbed":
        return testbed_job(payload)
    raise ConfigError("request", "kind", f"= {kind!r} is not allowed", "'scenario' or 'testbed'")


# ------------------------------------------------------------------------------------------ result files
def series_columns(series: dict) -> tuple[list[str], list[list]]:
    """CSV columns of a result's series: 1-D arrays as they are, 2-D ones as ``name[i]`` per column."""
    t = np.asarray(series.get("t", []), dtype=float)
    names, cols = ["t"], [t.tolist()]
    for k, v in series.items():
        if k == "t":
            continue
        a = np.asarray(v, dtype=float)
        if a.ndim == 1:
            names.append(k)
            cols.append(a.tolist())
        elif a.ndim == 2:
            for j in range(a.shape[1]):
                names.append(f"{k}[{j}]")
                cols.append(a[:, j].tolist())
    n = max((len(c) for c in cols), default=0)
    rows = [[c[i] if i < len(c) else "" for c in cols] for i in range(n)]
    return names, rows


def results_csv(rec: dict) -> str:
    res = rec.get("result") or {}
    buf = io.StringIO()
    buf.write(f"# run: {rec['id']}\n# title: {rec['title']}\n# created_utc: {rec['created']}\n")
    for k, v in (res.get("metrics") or {}).items():
        buf.write(f"# metric {k}: {json.dumps(v)}\n")
    if res.get("flag"):
        buf.write(f"# flag: {res['flag']}\n")
    buf.write(f"# inputs: {json.dumps(rec.get('inputs'), separators=(',', ':'))}\n")
    names, rows = series_columns(res.get("series") or {})
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for row in rows:
        w.writerow(["nan" if v is None else (repr(v) if isinstance(v, float) else v) for v in row])
    return buf.getvalue()


# ------------------------------------------------------------------------------------------ the app
class App:
    """Run store and the background worker (one run at a time, the rest queued)."""

    def __init__(self, runs_dir: str | Path | None = None):
        self.runs_dir = Path(runs_dir if runs_dir is not None else DEFAULT_RUNS_DIR).expanduser()
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        self.lock = threading.Lock()
        self.runs: dict[str, dict] = {}
        self.jobs: dict[str, Job] = {}
        self.queue: queue.Queue = queue.Queue()
        self._load()
        self.worker = threading.Thread(target=self._work, name="rcast-gui-worker", daemon=True)
        self.worker.start()

    # -- persistence -----------------------------------------------------------------------------
    def _path(self, run_id: str) -> Path:
        return self.runs_dir / f"{run_id}.json"

    def _load(self) -> None:
        for p in sorted(self.runs_dir.glob("*.json")):
            try:
                rec = json.loads(p.read_text())
                if not RUN_ID.match(str(rec.get("id", ""))) or rec["id"] != p.stem:
                    raise ValueError("no valid run id")
                self.runs[rec["id"]] = rec
            except (OSError, ValueError, KeyError, TypeError) as exc:
                log.warning("skipping %s: not a gui run file (%s)", p, exc)

    def _save(self, rec: dict) -> None:
        path = self._path(rec["id"])
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(rec, indent=1, allow_nan=False) + "\n")
        os.replace(tmp, path)

    # -- runs ------------------------------------------------------------------------------------
    def submit(self, payload: Any) -> dict:
        job = make_job(payload)  # ConfigError / DataError -> 400 (nothing queued)
        run_id = time.strftime("%Y%m%d-%H%M%S") + "-" + uuid.uuid4().hex[:6]
        rec = {"id": run_id, "kind": job.kind, "title": job.title, "status": "queued", "created": _now(),
               "started": None, "finished": None, "wall_time_s": None, "progress": {"done": 0, "total": 1},
               "inputs": jsonable(job.inputs), "chassis_toml": job.chassis_toml, "soil_toml": job.soil_toml,
               "result": None, "error": None}
        with self.lock:
            self.runs[run_id] = rec
            self.jobs[run_id] = job
        self.queue.put(run_id)
        return self.summary(run_id)

    def _work(self) -> None:
        while True:
            run_id = self.queue.get()
            if run_id is None:
                return
            try:
                self._run_one(run_id)
            except Exception:  # noqa: BLE001  (the worker must survive anything)
                log.exception("worker failure on run %s", run_id)

    def _run_one(self, run_id: str) -> None:
        with self.lock:
            rec = self.runs.get(run_id)
            job = self.jobs.pop(run_id, None)
            if rec is None or job is None:
                return
            rec["status"] = "running"
            rec["started"] = _now()
        t0 = time.time()

        def progress(done, total=None):
            with self.lock:
                tot = rec["progress"]["total"] if total is None else int(total)
                rec["progress"] = {"done": int(done), "total": max(int(tot), 1)}

        try:
            metrics, series, frames, flag = job.call(progress)
            result = {"metrics": jsonable(metrics), "series": jsonable(series),
                      "frames": jsonable(frames) if frames is not None else None, "flag": flag}
            status, error = "done", None
        except (ConfigError, DataError) as exc:
            result, status, error = None, "error", str(exc)
        except Exception as exc:  # noqa: BLE001
            log.exception("run %s failed", run_id)
            result, status, error = None, "error", f"the run failed: {type(exc).__name__}: {exc}"
        try:
            from rcast_jax.io import provenance
            prov = jsonable(provenance(config=rec["inputs"]))
        except Exception:  # noqa: BLE001
            log.exception("provenance of run %s", run_id)
            prov = None
        with self.lock:
            rec.update(result=result, status=status, error=error, finished=_now(),
                       wall_time_s=round(time.time() - t0, 3), provenance=prov)
            if status == "done":
                rec["progress"] = {"done": rec["progress"]["total"], "total": rec["progress"]["total"]}
            try:
                self._save(rec)
            except (OSError, ValueError) as exc:
                log.exception("could not save run %s", run_id)
                rec["save_error"] = f"could not save the run to {self.runs_dir}: {exc}"

    def get(self, run_id: str) -> dict:
        with self.lock:
            rec = self.runs.get(run_id)
            if rec is None:
                raise HttpError(404, f"run {run_id!r} does not exist")
            out = json.loads(json.dumps(rec))  # a consistent snapshot
            out["queue_position"] = self._position(run_id)
        return out

    def _position(self, run_id: str) -> int | None:  # call with the lock held
        queued = [r["id"] for r in sorted(self.runs.values(), key=lambda r: r["id"]) if r["status"] == "queued"]
        return queued.index(run_id) + 1 if run_id in queued else None

    def summary(self, run_id: str) -> dict:
        with self.lock:
            rec = self.runs[run_id]
            out = {k: rec.get(k) for k in ("id", "kind", "title", "status", "created", "finished", "wall_time_s",
                                           "progress", "error")}
            out["progress"] = dict(out["progress"] or {})
            out["metrics"] = dict((rec.get("result") or {}).get("metrics") or {})
            out["flag"] = (rec.get("result") or {}).get("flag")
            out["has_chassis_toml"] = bool(rec.get("chassis_toml"))
            out["has_soil_toml"] = bool(rec.get("soil_toml"))
        return out

    def list(self) -> list[dict]:
        with self.lock:
            ids = sorted(self.runs, reverse=True)
        return [self.summary(i) for i in ids]

    def delete(self, run_id: str) -> None:
        with self.lock:
            rec = self.runs.get(run_id)
            if rec is None:
                raise HttpError(404, f"run {run_id!r} does not exist")
            if rec["status"] in ("queued", "running"):
                raise HttpError(409, f"run {run_id} is {rec['status']}; it can be deleted once it has finished")
            del self.runs[run_id]
            self._path(run_id).unlink(missing_ok=True)

    def close(self) -> None:
        self.queue.put(None)
        self.worker.join(timeout=5.0)

    # -- downloads -------------------------------------------------------------------------------
    def download(self, run_id: str, name: str) -> tuple[str, bytes]:
        rec = self.get(run_id)
        if name == "inputs.json":
            return "application/json", _dump({"id": rec["id"], "kind": rec["kind"], "title": rec["title"],
                                               "inputs": rec["inputs"]})
        if name in ("config.toml", "soil.toml"):
            text = rec.get("chassis_toml" if name == "config.toml" else "soil_toml")
            if not text:
                what = "chassis" if name == "config.toml" else "soil"
                raise HttpError(404, f"run {run_id} has no {what} config")
            return "application/toml; charset=utf-8", text.encode()
        if rec["status"] != "done":
            raise HttpError(409, f"run {run_id} is {rec['status']}: it has no results"
                            + (f" ({rec['error']})" if rec.get("error") else ""))
        if name == "results.json":
            res = rec["result"]
            return "application/json", _dump({"id": rec["id"], "kind": rec["kind"], "title": rec["title"],
                                               "metrics": res["metrics"], "series": res["series"],
                                               "frames": res["frames"], "flag": res["flag"],
                                               "inputs": rec["inputs"], "provenance": rec.get("provenance")})
        if name == "results.csv":
            return "text/csv; charset=utf-8", results_csv(rec).encode()
        raise HttpError(404, f"no download {name!r} (results.csv, results.json, inputs.json, config.toml, soil.toml)")


def _dump(obj: Any) -> bytes:
    return json.dumps(jsonable(obj), indent=1, allow_nan=False).encode()


def options(app: "App | None" = None) -> dict:
    from rcast_jax.scenarios import registry, treads
    from rcast_jax.terramechanics import effect_names, soil_names
    from rcast_jax.terramechanics.effects import get as get_effect

    scen = []
    for n in registry.names():
        s = registry.get(n)
        scen.append({"name": s.name, "title": s.title, "description": s.description, "needs_soil": s.needs_soil,
                     "params": [dataclasses.asdict(p) for p in s.params]})
    eff = [{"name": e, "summary": get_effect(e).summary} for e in effect_names()]
    tr = [{"id": i, **wheel_dict(w)} for i, w in treads.five_treads()]
    return jsonable({"chassis": chassis_names(), "soils": list(soil_names()), "scenarios": scen, "effects": eff,
                     "treads": tr, "runs_dir": str(app.runs_dir) if app is not None else None})


# ------------------------------------------------------------------------------------------ HTTP
class Handler(BaseHTTPRequestHandler):
    server_version = "rcast-gui/0.1"
    app: App  # set on the subclass made by make_server

    def log_message(self, fmt, *args):  # the server log, not stderr noise
        log.info("%s %s", self.address_string(), fmt % args)

    def do_GET(self):
        self._dispatch("GET")

    def do_POST(self):
        self._dispatch("POST")

    def do_DELETE(self):
        self._dispatch("DELETE")

    def _dispatch(self, method: str) -> None:
        headers: dict = {}
        try:
            status, ctype, body, headers = self._route(method, urlparse(self.path).path)
        except HttpError as exc:
            status, ctype, body = exc.status, "application/json", _dump({"error": str(exc)})
        except (ConfigError, DataError) as exc:
            status, ctype, body = 400, "application/json", _dump({"error": str(exc)})
        except Exception as exc:  # noqa: BLE001  (the server keeps serving; the traceback goes to the log)
            log.exception("%s %s failed", method, self.path)
            status, ctype, body = 500, "application/json", _dump(
                {"error": f"internal error ({type(exc).__name__}: {exc}); see the server log"})
        try:
            self.send_response(status)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            for k, v in headers.items():
                self.send_header(k, v)
            self.end_headers()
            if method != "HEAD":
                self.wfile.write(body)
        except (BrokenPipeError, ConnectionResetError):
            pass

    def _json_body(self) -> Any:
        n = int(self.headers.get("Content-Length") or 0)
        if n > MAX_BODY:
            raise HttpError(413, f"request too large ({n} bytes; at most {MAX_BODY})")
        raw = self.rfile.read(n) if n else b""
        try:
            return json.loads(raw.decode("utf-8") or "null")
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise HttpError(400, f"the request is not valid JSON ({exc})") from None

    def _route(self, method: str, path: str):
        ok = lambda obj: (200, "application/json", _dump(obj), {})  # noqa: E731
        app = self.app
        parts = [p for p in path.split("/") if p]
        if method == "GET" and (not parts or parts == ["index.html"]):
            return self._static("index.html")
        if method == "GET" and len(parts) == 2 and parts[0] == "static":
            return self._static(parts[1])
        if not parts or parts[0] != "api":
            raise HttpError(404, f"no page {path}")
        rest = parts[1:]
        if method == "GET" and rest == ["health"]:
            return ok({"ok": True})
        if method == "GET" and rest == ["options"]:
            return ok(options(app))
        if method == "GET" and len(rest) == 2 and rest[0] == "chassis":
            ch = resolve_chassis({"name": rest[1]})
            return ok({**chassis_form(ch.cfg), "origin": ch.origin, "toml": ch.text})
        if method == "POST" and rest == ["chassis", "check"]:
            body = self._json_body() or {}
            ch = resolve_chassis(body.get("chassis"))
            ch = apply_overrides(ch, parse_overrides(ch.cfg, body.get("overrides")))
            return ok({**chassis_form(ch.cfg), "origin": ch.origin})
        if method == "POST" and rest == ["soil", "check"]:
            body = self._json_body() or {}
            soil, info = resolve_soil(body.get("soil"))
            return ok(info)
        if rest == ["runs"]:
            if method == "GET":
                return ok({"runs": app.list()})
            if method == "POST":
                return ok(app.submit(self._json_body()))
        if len(rest) >= 2 and rest[0] == "runs":
            run_id = rest[1]
            if not RUN_ID.match(run_id):
                raise HttpError(404, f"run {run_id!r} does not exist")
            if len(rest) == 2 and method == "GET":
                return ok(app.get(run_id))
            if len(rest) == 2 and method == "DELETE":
                app.delete(run_id)
                return ok({"deleted": run_id})
            if len(rest) == 3 and method == "GET":
                ctype, body = app.download(run_id, rest[2])
                return 200, ctype, body, {"Content-Disposition": f'attachment; filename="{run_id}_{rest[2]}"'}
        raise HttpError(404 if method == "GET" else 405, f"no API {method} {path}")

    def _static(self, name: str):
        if not re.match(r"^[\w.-]+$", name) or name.startswith("."):
            raise HttpError(404, f"no file {name}")
        p = STATIC_DIR / name
        if not p.is_file():
            raise HttpError(404, f"no file {name}")
        return 200, CONTENT_TYPES.get(p.suffix, "application/octet-stream"), p.read_bytes(), {}


def make_server(host: str = "127.0.0.1", port: int = 8765, runs_dir=None) -> tuple[ThreadingHTTPServer, App]:
    """A ready (not yet serving) server and its app; ``port=0`` picks a free port (``server.server_address``)."""
    import jax
    jax.config.update("jax_enable_x64", True)  # as the CLI: validation and results in float64
    app = App(runs_dir)
    handler = type("BoundHandler", (Handler,), {"app": app})
    httpd = ThreadingHTTPServer((host, port), handler)
    httpd.daemon_threads = True
    return httpd, app


def _stop_on_signals() -> None:
    """Ctrl-C (SIGINT) and SIGTERM stop the server cleanly, also where the process was started with SIGINT
    ignored (a background job of a non-interactive shell, where Python installs no Ctrl-C handler)."""
    import signal

    def stop(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, stop)


def serve(host: str = "127.0.0.1", port: int = 8765, runs_dir=None) -> int:
    """Serve the GUI until interrupted (Ctrl-C); returns the exit code."""
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    log.setLevel(logging.INFO)
    try:
        httpd, app = make_server(host, port, runs_dir)
    except OSError as exc:
        raise ConfigError("--port", None, f"= {port} cannot be used on {host} ({exc.strerror or exc})",
                          "a free port (--port 0 picks one)") from None
    h, p = httpd.server_address[:2]
    _stop_on_signals()
    print(f"rcast gui: serving on http://{h}:{p}/  (runs in {app.runs_dir}; Ctrl-C stops)", flush=True)
    try:
        httpd.serve_forever()
    except KeyboardInterrupt:
        print("rcast gui: stopped", flush=True)
    finally:
        httpd.server_close()
        app.close()
    return 0
