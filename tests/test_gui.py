"""``rcast gui``: the JSON API (urllib, no browser) and the page end to end in headless Chromium (Playwright).

The browser tests skip when Playwright or /usr/bin/chromium is missing. Every test is self-contained (the
suite runs under pytest-xdist); each starts from the module's server (a free port, a temporary runs
directory). Screenshots of the main views go to ``results/gui/``.
"""
from __future__ import annotations

import csv
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
import urllib.error
import urllib.request
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from rcast_jax.chassis import families, load_chassis
from rcast_jax.core.tomlcfg import table_from_dict
from rcast_jax.gui import server as gui
from rcast_jax.scenarios import registry, testbed, treads
from rcast_jax.terramechanics import ModelSpec, load_soil
from rcast_jax.terramechanics.params import BASE_NAMES, soil_from_dict, soil_from_table

RANK_PROMOTION = "allow"  # the server's worker steps MJX (step_descent)
REPO = Path(__file__).resolve().parents[1]
# Screenshots go to a temporary folder; the README's images are made on purpose with
# RCAST_GUI_SHOTS=results/gui .venv/bin/python -m pytest tests/test_gui.py (a plain test run changes no tracked file)
SHOTS = Path(os.environ.get("RCAST_GUI_SHOTS") or tempfile.mkdtemp(prefix="rcast_gui_shots_"))
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
REL = 1e-5  # the page shows 6 significant digits


# ------------------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def srv(tmp_path_factory):
    runs = tmp_path_factory.mktemp("gui_runs")
    httpd, app = gui.make_server("127.0.0.1", 0, runs)
    thread = threading.Thread(target=httpd.serve_forever, name="gui-test-server", daemon=True)
    thread.start()
    yield SimpleNamespace(url=f"http://127.0.0.1:{httpd.server_address[1]}", app=app, runs_dir=runs)
    httpd.shutdown()
    httpd.server_close()
    app.close()


def request(srv, method: str, path: str, body=None) -> tuple[int, bytes, dict]:
    data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    req = urllib.request.Request(srv.url + path, data=data, method=method,
                                 headers={"Content-Type": "application/json"} if data is not None else {})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, r.read(), dict(r.headers)
    except urllib.error.HTTPError as exc:
        with exc:
            return exc.code, exc.read(), dict(exc.headers)


def api(srv, method: str, path: str, body=None, status: int = 200):
    code, raw, _ = request(srv, method, path, body)
    out = json.loads(raw)
    assert code == status, out
    return out


def wait_run(srv, run_id: str, timeout: float = 120.0) -> dict:
    t0 = time.time()
    while time.time() - t0 < timeout:
        rec = api(srv, "GET", f"/api/runs/{run_id}")
        if rec["status"] in ("done", "error"):
            return rec
        time.sleep(0.1)
    raise AssertionError(f"run {run_id} did not finish in {timeout} s")


def library_testbed(soil, tread_id, load, slips, effects=("grouser_thrust",)):
    wheel = dict(treads.five_treads())[tread_id]
    return testbed.run(soils=[soil], soil_names=[soil.name], wheels=[wheel], wheel_ids=[tread_id], loads=[load],
                       slips=slips, mode="steady", spec=ModelSpec(effects=effects),
                       settings=testbed.TestbedSettings(trials=1, variability=0.0))


def fit_json(k_phi_scale=1.3, cohesion=500.0) -> tuple[str, object]:
    """A fit.json as written by ``rcast fit-soil`` (params = every soil key) and the soil it describes."""
    params = load_soil("dry_sand").as_dict()
    params["k_phi"] *= k_phi_scale
    params["cohesion"] = cohesion
    text = json.dumps({"params": params, "free": ["k_phi", "cohesion"], "effects": [], "mode": "steady",
                       "converged": True, "provenance": {"package": "rcast-jax"}})
    base = {k: params[k] for k in BASE_NAMES}
    eff = {k: v for k, v in params.items() if k not in BASE_NAMES and k != "gravity"}
    soil = soil_from_dict({**base, "gravity": params["gravity"], "source": "test", "name": "fitted_soil",
                           "effects": eff})
    return text, soil


def bad_chassis_toml() -> bytes:
    text = (REPO / "configs" / "chassis" / "rb_val.toml").read_text()
    assert "radius = 0.125" in text
    return text.replace("radius = 0.125", "radius = -0.1").encode()


# ------------------------------------------------------------------------------------------ API (no browser)
def test_options_follow_the_registries(srv):
    o = api(srv, "GET", "/api/options")
    assert [s["name"] for s in o["scenarios"]] == list(registry.names())
    for s in o["scenarios"]:
        sc = registry.get(s["name"])
        assert s["needs_soil"] == sc.needs_soil and s["title"] == sc.title
        assert [(p["name"], p["default"], p["lo"], p["hi"]) for p in s["params"]] == \
            [(p.name, p.default, p.lo, p.hi) for p in sc.params]
    assert "rb_val" in o["chassis"] and "dry_sand" in o["soils"]
    assert [t["id"] for t in o["treads"]] == [i for i, _ in treads.five_treads()]
    ch = api(srv, "GET", "/api/chassis/rb_val")
    assert ch["fields"]["wheel_radius"] == load_chassis("rb_val").wheel_radius
    assert {f["name"] for f in ch["field_specs"]} >= {"wheel_radius", "rear_wheel", "bogie_pivot", "middle_wheel",
                                                      "front_wheel", "body_mass"}
    text = (REPO / "configs" / "soils" / "clay.toml").read_text()
    info = api(srv, "POST", "/api/soil/check", {"soil": {"soil_toml": text, "filename": "clay.toml"}})
    assert info["params"] == pytest.approx(load_soil("clay").as_dict(), rel=1e-15)
    code, html, headers = request(srv, "GET", "/")
    assert code == 200 and headers["Content-Type"].startswith("text/html")
    for page in (html.decode(), request(srv, "GET", "/static/app.js")[1].decode()):
        assert 'src="http' not in page and 'href="http' not in page and "import(" not in page  # works offline


def test_api_testbed_run_matches_library_and_downloads(srv):
    body = {"kind": "testbed", "soil": {"name": "dry_sand"}, "tread": {"id": "g18_angled"}, "load_N": "40",
            "slips": "0.5, 0.1, 0.3", "effects": ["grouser_thrust"]}
    run_id = api(srv, "POST", "/api/runs", body)["id"]
    rec = wait_run(srv, run_id)
    assert rec["status"] == "done", rec["error"]
    ds = library_testbed(load_soil("dry_sand"), "g18_angled", 40.0, [0.1, 0.3, 0.5])
    s = rec["result"]["series"]
    np.testing.assert_array_equal(s["t"], ds.slip)
    for k in ("drawbar_pull_N", "torque_Nm", "sinkage_m"):
        np.testing.assert_allclose(s[k], getattr(ds, k), rtol=1e-12)
    assert rec["result"]["metrics"]["max_drawbar_pull_N"] == pytest.approx(float(np.max(ds.drawbar_pull_N)), rel=1e-12)

    code, raw, headers = request(srv, "GET", f"/api/runs/{run_id}/results.csv")
    assert code == 200 and "attachment" in headers["Content-Disposition"]
    rows = list(csv.DictReader(line for line in io.StringIO(raw.decode()) if not line.startswith("#")))
    np.testing.assert_allclose([float(r["drawbar_pull_N"]) for r in rows], ds.drawbar_pull_N, rtol=1e-12)
    res = json.loads(request(srv, "GET", f"/api/runs/{run_id}/results.json")[1])
    assert res["series"]["sinkage_m"] == s["sinkage_m"] and res["provenance"]["package"] == "rcast-jax"
    inputs = json.loads(request(srv, "GET", f"/api/runs/{run_id}/inputs.json")[1])["inputs"]
    assert inputs["tread"]["id"] == "g18_angled" and inputs["slips"] == [0.1, 0.3, 0.5]
    soil_toml = request(srv, "GET", f"/api/runs/{run_id}/soil.toml")[1].decode()
    back = soil_from_table(table_from_dict(tomllib.loads(soil_toml), "soil.toml"))
    assert back.as_dict() == pytest.approx(load_soil("dry_sand").as_dict(), rel=1e-15)
    assert api(srv, "GET", f"/api/runs/{run_id}/config.toml", status=404)["error"]  # a testbed run has no chassis

    # persisted: a new server on the same runs directory lists the run with its result
    app2 = gui.App(srv.runs_dir)
    try:
        assert app2.get(run_id)["result"]["series"] == s
    finally:
        app2.close()
    assert any(r["id"] == run_id for r in api(srv, "GET", "/api/runs")["runs"])


def test_api_scenario_with_chassis_overrides_matches_cfg_replace(srv):
    soil = load_soil("dry_sand")
    body = {"kind": "scenario", "scenario": "single_wheel_testbed", "chassis": {"name": "rb_val"},
            "overrides": {"wheel_radius": "0.15", "grousers": "12", "grouser_height": 0.01},
            "soil": {"name": "dry_sand"}, "params": {"load_N": "80", "slips": "5"}}
    run_id = api(srv, "POST", "/api/runs", body)["id"]
    rec = wait_run(srv, run_id)
    assert rec["status"] == "done", rec["error"]
    cfg = load_chassis("rb_val").replace(wheel_radius=0.15, grousers=12, grouser_height=0.01)
    ref = registry.get("single_wheel_testbed").run(cfg, soil, {"load_N": 80, "slips": 5})
    assert rec["result"]["metrics"] == pytest.approx(ref.metrics, rel=1e-12)
    np.testing.assert_allclose(rec["result"]["series"]["drawbar_pull_N"], ref.series["drawbar_pull_N"], rtol=1e-12)
    # the chassis TOML download reproduces the run's config with the CLI's reader
    text = request(srv, "GET", f"/api/runs/{run_id}/config.toml")[1].decode()
    back = families.from_table(table_from_dict(tomllib.loads(text), "config.toml"))
    assert (back.wheel_radius, back.grousers, back.grouser_height) == (0.15, 12, 0.01)
    assert back.front_wheel == cfg.front_wheel and back.body_mass == cfg.body_mass


BAD_INPUTS = [
    ({"scenario": "single_wheel_testbed", "chassis": {"toml": bad_chassis_toml().decode(), "filename": "bad.toml"},
      "soil": {"name": "dry_sand"}}, ["bad.toml: key 'wheels.radius' = -0.1 is out of range", "> 0 [m]"]),
    ({"scenario": "single_wheel_testbed", "chassis": {"toml": "family = [", "filename": "x.toml"}},
     ["x.toml", "is not valid TOML"]),
    ({"scenario": "single_wheel_testbed", "soil": {"name": "dry_sand"}, "params": {"load_N": "1e9"}},
     ["scenario parameters: key 'load_N' = 1e+09 is out of range", "[1, 5000] N"]),
    ({"scenario": "single_wheel_testbed", "soil": {"name": "dry_sand"}, "params": {"slips": "many"}},
     ["key 'slips'", "is not a number"]),
    ({"scenario": "no_such_case"}, ["is not a known scenario", "step_descent"]),
    ({"scenario": "single_wheel_testbed", "soil": {"name": "mud"}}, ["'mud' is not a library soil"]),
    ({"scenario": "single_wheel_testbed", "overrides": {"wheel_radius": "-0.1"}, "soil": {"name": "dry_sand"}},
     ["chassis overrides: key 'wheels.radius' = -0.1 is out of range"]),
    ({"scenario": "single_wheel_testbed", "overrides": {"front_wheel": ["-0.1", "-0.15"]}, "soil": {"name": "dry_sand"}},
     ["bogie.front_wheel", "overlap"]),
    ({"scenario": "single_wheel_testbed", "overrides": {"wings": 2}, "soil": {"name": "dry_sand"}},
     ["'wings' is not an editable chassis field"]),
    ({"kind": "testbed", "soil": {"fit_json": "{not json", "filename": "fit.json"}}, ["fit.json", "not valid JSON"]),
    ({"kind": "testbed", "soil": {"fit_json": json.dumps({"params": {"k_phi": 1.0}}), "filename": "fit.json"}},
     ["fit.json: key 'n' is missing"]),
    ({"kind": "testbed", "soil": {"soil_toml": "n = 1.1", "filename": "s.toml"}}, ["s.toml: key 'k_c' is missing"]),
    ({"kind": "testbed", "soil": {"name": "dry_sand"}, "tread": {"id": "custom", "radius": "-1", "width": "0.05"}},
     ["custom wheel: key 'radius' = -1.0 is out of range"]),
    ({"kind": "testbed", "soil": {"name": "dry_sand"}, "slips": "0.2, 1.5"}, ["testbed: key 'slips' = 1.5 is out of range"]),
    ({"kind": "testbed", "soil": {"name": "dry_sand"}, "effects": ["magic"]}, ["effects: key 'magic' is not a known effect"]),
    ({"kind": "testbed", "soil": {"name": "dry_sand", "overrides": "k_phi=-5"}}, ["soil overrides: key 'k_phi'"]),
]


@pytest.mark.parametrize("payload, expected", BAD_INPUTS)
def test_api_bad_input_gives_a_readable_message(srv, payload, expected):
    code, raw, _ = request(srv, "POST", "/api/runs", {"kind": "scenario", **payload})
    msg = json.loads(raw)["error"]
    assert code == 400
    for e in expected:
        assert e in msg
    assert "Traceback" not in msg and "File \"" not in msg
    assert api(srv, "GET", "/api/health") == {"ok": True}


def test_api_protocol_errors_and_failed_runs(srv, monkeypatch):
    code, raw, _ = request(srv, "POST", "/api/runs", b"{oops")
    assert code == 400 and "not valid JSON" in json.loads(raw)["error"]
    assert "no API" in api(srv, "GET", "/api/nothing", status=404)["error"]
    assert "does not exist" in api(srv, "GET", "/api/runs/20000101-000000-abcdef", status=404)["error"]
    assert request(srv, "GET", "/static/..%2Fserver.py")[0] == 404

    def broken(payload):  # a run that fails inside the worker (not a validation error)
        def call(progress):
            progress(1, 3)
            raise RuntimeError("solver exploded")
        return gui.Job("testbed", "broken run", {"kind": "testbed"}, call)

    monkeypatch.setattr(gui, "make_job", broken)
    rec = wait_run(srv, api(srv, "POST", "/api/runs", {"kind": "testbed"})["id"])
    assert rec["status"] == "error" and rec["error"] == "the run failed: RuntimeError: solver exploded"
    assert "attachment" not in request(srv, "GET", f"/api/runs/{rec['id']}/results.csv")[2].get("Content-Disposition", "")
    monkeypatch.undo()
    ok = wait_run(srv, api(srv, "POST", "/api/runs", {"kind": "testbed", "soil": {"name": "clay"},
                                                       "slips": [0.2], "effects": []})["id"])
    assert ok["status"] == "done"  # the worker survived
    assert api(srv, "DELETE", f"/api/runs/{rec['id']}") == {"deleted": rec["id"]}
    assert not (srv.runs_dir / f"{rec['id']}.json").exists()


# ------------------------------------------------------------------------------------------ browser
@pytest.fixture(scope="module")
def page(srv):
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    if not CHROMIUM.exists():
        pytest.skip("/usr/bin/chromium is not installed (apt-get install chromium)")
    profile = tempfile.mkdtemp(prefix="rcast-gui-chromium-")
    pw = sync_api.sync_playwright().start()
    try:
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=str(CHROMIUM), headless=True,
                                                    args=CHROMIUM_ARGS, viewport={"width": 1320, "height": 900})
        pg = ctx.new_page()
        pg.set_default_timeout(30_000)
        errors = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.errors = errors
        yield pg
        ctx.close()
    finally:
        pw.stop()
        shutil.rmtree(profile, ignore_errors=True)


def open_page(page, srv, tab="scenario"):
    page.goto(srv.url + "/")
    page.wait_for_selector("body[data-ready='1']")
    page.click(f"#tab-btn-{tab}")
    return page


def shot(page, name):
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.evaluate("window.scrollTo(0, 0)")
    path = SHOTS / name
    page.screenshot(path=str(path))
    assert path.stat().st_size < 300_000


def shown(text: str) -> float:
    return float(text.strip())


def check_table(page, view: str, series: dict):
    """The page's data table shows every series value (6 significant digits)."""
    for k, v in series.items():
        cells = page.locator(f"{view} table.data td[data-col='{k}']").all_inner_texts()
        assert len(cells) == len(v), k
        assert [shown(c) for c in cells] == pytest.approx(list(map(float, v)), rel=REL, abs=1e-12), k


def test_browser_scenario_run_shows_the_library_numbers(page, srv):
    open_page(page, srv)
    page.select_option("#scenario-select", "single_wheel_testbed")
    page.select_option("#sc-soil-select", "dry_sand")
    page.fill("#param-load_N", "80")
    page.fill("#param-slips", "6")
    page.click("#sc-run")
    page.wait_for_selector("#sc-view table.metrics", timeout=60_000)
    ref = registry.get("single_wheel_testbed").run(load_chassis("rb_val"), load_soil("dry_sand"),
                                                    {"load_N": 80, "slips": 6})
    for k, v in ref.metrics.items():
        assert shown(page.inner_text(f"#sc-view tr[data-metric='{k}'] td.value")) == pytest.approx(v, rel=REL)
    check_table(page, "#sc-view", {k: ref.series[k] for k in ("slip", "drawbar_pull_N", "torque_Nm", "sinkage_m")})
    plots = page.locator("#sc-view svg.plot")
    assert plots.count() == 3  # every series but the axis ('t' = 'slip')
    for name in ("drawbar_pull_N", "torque_Nm", "sinkage_m"):
        pts = page.get_attribute(f"#sc-view svg.plot[data-series='{name}'] polyline", "points")
        assert len(pts.split()) == 6
    assert page.locator("#sc-view svg.animation").count() == 0  # this scenario has no frames
    assert page.is_hidden("#sc-error") and not page.errors
    shot(page, "scenario_testbed.png")


def test_browser_testbed_page_with_uploaded_fit_json(page, srv):
    open_page(page, srv, "testbed")
    text, soil = fit_json()
    page.set_input_files("#tb-soil-file", files=[{"name": "fit.json", "mimeType": "application/json",
                                                  "buffer": text.encode()}])
    page.wait_for_function("document.querySelector('#tb-soil-select').value === '__upload__'")
    page.wait_for_function("document.querySelector('#tb-soil-info').textContent.includes('fitted_soil')")
    page.select_option("#tb-tread", "g18_straight")
    assert page.is_hidden("#tb-custom")  # the custom-wheel fields only show for 'custom'
    page.fill("#tb-load", "40")
    page.fill("#tb-slips", "0.1, 0.3, 0.5, 0.7")
    assert page.is_checked("#tb-effects input[value='grouser_thrust']")
    page.click("#tb-run")
    page.wait_for_selector("#tb-view table.metrics", timeout=60_000)
    ds = library_testbed(soil, "g18_straight", 40.0, [0.1, 0.3, 0.5, 0.7])
    check_table(page, "#tb-view", {"slip": ds.slip, "drawbar_pull_N": ds.drawbar_pull_N, "torque_Nm": ds.torque_Nm,
                                   "sinkage_m": ds.sinkage_m})
    assert shown(page.inner_text("#tb-view tr[data-metric='max_drawbar_pull_N'] td.value")) == \
        pytest.approx(float(np.max(ds.drawbar_pull_N)), rel=REL)
    assert page.locator("#tb-view svg.plot").count() == 3
    assert "fitted_soil" in page.inner_text("#tb-view .run-title")
    shot(page, "testbed.png")
    # a custom wheel with a bad radius: the make_wheel message, and the page keeps working
    page.select_option("#tb-tread", "custom")
    assert page.is_visible("#tb-radius")
    page.fill("#tb-radius", "-0.2")
    page.click("#tb-run")
    page.wait_for_selector("#tb-error:not([hidden])")
    assert "custom wheel: key 'radius' = -0.2 is out of range" in page.inner_text("#tb-error")
    assert not page.errors


def test_browser_bad_input_shows_a_readable_message(page, srv):
    open_page(page, srv)
    page.set_input_files("#chassis-file", files=[{"name": "bad.toml", "mimeType": "text/plain",
                                                  "buffer": bad_chassis_toml()}])
    page.wait_for_selector("#sc-error:not([hidden])")
    msg = page.inner_text("#sc-error")
    assert "bad.toml: key 'wheels.radius' = -0.1 is out of range; allowed: > 0 [m]" in msg
    assert "Traceback" not in msg
    assert page.input_value("#chassis-select") == "rb_val"  # the bad upload is not taken
    page.select_option("#scenario-select", "single_wheel_testbed")
    page.fill("#param-load_N", "99999")
    page.click("#sc-run")
    page.wait_for_function("document.querySelector('#sc-error').textContent.includes('load_N')")
    assert "scenario parameters: key 'load_N' = 99999 is out of range; allowed: [1, 5000] N" in \
        page.inner_text("#sc-error")
    shot(page, "error.png")
    # a bad chassis override in the form
    page.fill("#param-load_N", "50")
    page.fill("#ov-wheel_radius", "abc")
    page.click("#sc-run")
    page.wait_for_function("document.querySelector('#sc-error').textContent.includes('wheels.radius')")
    assert "chassis overrides: key 'wheels.radius' = 'abc' is not a number" in page.inner_text("#sc-error")
    # the server still serves: a good run goes through and clears the message
    page.fill("#ov-wheel_radius", "0.125")
    page.fill("#param-slips", "3")
    page.click("#sc-run")
    page.wait_for_selector("#sc-view table.metrics", timeout=60_000)
    assert page.is_hidden("#sc-error") and not page.errors


def test_browser_step_descent_progress_and_animation(page, srv):
    open_page(page, srv)
    page.select_option("#scenario-select", "step_descent")
    assert page.is_disabled("#sc-soil-select")  # this scenario needs no soil
    page.fill("#param-step_height_m", "0.06")
    page.fill("#param-points", "5")
    page.click("#sc-run")
    page.wait_for_selector("#sc-view progress")
    assert any(w in page.inner_text("#sc-view .run-status") for w in ("queued", "running"))
    page.wait_for_selector("#sc-view svg.animation", timeout=120_000)
    run_id = page.inner_text("#sc-view p.doc").split()[1]
    rec = srv.app.get(run_id)
    assert rec["status"] == "done" and rec["result"]["flag"] is None
    for k, v in rec["result"]["metrics"].items():
        assert shown(page.inner_text(f"#sc-view tr[data-metric='{k}'] td.value")) == pytest.approx(v, rel=REL)
    fr = rec["result"]["frames"]
    assert page.locator("#sc-view svg.animation circle.wheel").count() == 3  # the left side
    assert page.locator("#sc-view svg.animation line.link").count() == 5
    assert page.locator("#sc-view svg.animation polyline.terrain").count() == 1
    page.wait_for_function("document.querySelector('#sc-view svg.animation').dataset.frame !== '0'")  # it plays
    page.click("#sc-view .anim-play")  # pause, then show frame 3
    page.eval_on_selector("#sc-view .anim-slider", "e => { e.value = '3'; e.dispatchEvent(new Event('input')); }")
    names = fr["body_names"]
    for i, c in enumerate(page.locator("#sc-view svg.animation circle.wheel").all()):
        b = names.index(c.get_attribute("data-body"))
        assert float(c.get_attribute("cx")) == pytest.approx(fr["body_xyz"][3][b][0], rel=1e-9)
        assert float(c.get_attribute("cy")) == pytest.approx(-fr["body_xyz"][3][b][2], rel=1e-9)
    assert "frame 4 / 5" in page.inner_text("#sc-view .anim-label")
    assert page.locator("#sc-view svg.plot").count() == 3  # mu_quasistatic, mu_dynamic, z_measured_m against z_m
    assert not page.errors
    shot(page, "step_descent.png")


def test_browser_renders_any_result_generically(page, srv):
    """A future scenario's result: 2-D (T, n_wheels) series, NaN (null) values, a flag: all shown."""
    open_page(page, srv, "runs")
    rec = {"id": "20260101-000000-abcdef", "title": "synthetic", "created": "2026-01-01T00:00:00Z",
           "wall_time_s": 1.0, "status": "done",
           "result": {"metrics": {"a_m": 1.5, "nan_metric": None}, "flag": "flipped over", "frames": None,
                      "series": {"t": [0.0, 0.5, 1.0], "slip_per_wheel": [[0.1, 0.2], [0.2, 0.3], [None, 0.4]],
                                 "x_m": [1.0, 2.0, 3.0]}}}
    page.evaluate("rec => renderResult(document.querySelector('#run-detail'), rec)", rec)
    assert page.inner_text("#run-detail .flag") == "Flag: flipped over"
    assert page.inner_text("#run-detail tr[data-metric='nan_metric'] td.value") == "nan"
    lines = page.locator("#run-detail svg.plot[data-series='slip_per_wheel'] polyline").all()
    assert [len(pl.get_attribute("points").split()) for pl in lines] == [2, 3]  # NaN breaks the first line
    assert page.locator("#run-detail svg.plot").count() == 2
    assert page.locator("#run-detail table.data td[data-col='slip_per_wheel[1]']").all_inner_texts() == \
        ["0.2", "0.3", "0.4"]
    assert page.locator("#run-detail table.data td[data-col='t']").count() == 3
    assert not page.errors


def test_browser_runs_list_compare_and_download(page, srv):
    ids = []
    for load in ("30", "60"):  # two runs of our own (tests may run in other processes)
        body = {"kind": "testbed", "soil": {"name": "dry_sand"}, "tread": {"id": "g9_straight"}, "load_N": load,
                "slips": "0.1, 0.3, 0.5"}
        ids.append(api(srv, "POST", "/api/runs", body)["id"])
    recs = [wait_run(srv, i) for i in ids]
    open_page(page, srv, "runs")
    page.wait_for_selector(f"#runs-table tr[data-run-id='{ids[1]}']")
    page.check(f"input[name='cmp-a'][value='{ids[0]}']")
    page.check(f"input[name='cmp-b'][value='{ids[1]}']")
    page.click("#cmp-go")
    page.wait_for_selector("#run-detail .compare-metrics")
    for k in recs[0]["result"]["metrics"]:
        row = f"#run-detail .compare-metrics tr[data-metric='{k}']"
        assert shown(page.inner_text(f"{row} td[data-run='A']")) == pytest.approx(recs[0]["result"]["metrics"][k], rel=REL)
        assert shown(page.inner_text(f"{row} td[data-run='B']")) == pytest.approx(recs[1]["result"]["metrics"][k], rel=REL)
    assert page.locator("#run-detail .overlay svg.plot").count() == 3
    assert page.locator("#run-detail .compare .cmp-a svg.plot").count() == 3
    href = page.get_attribute(f"#runs-table tr[data-run-id='{ids[0]}'] a[href$='results.csv']", "href")
    resp = page.request.get(srv.url + href)
    assert resp.status == 200 and "drawbar_pull_N" in resp.text()
    assert not page.errors
    shot(page, "compare.png")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_cli_rcast_gui_serves_and_stops(tmp_path, sig):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-c", "import sys; from rcast_jax.cli.main import main; sys.exit(main(sys.argv[1:]))",
           "gui", "--port", "0", "--runs-dir", str(tmp_path / "runs")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=REPO)
    try:
        line = proc.stdout.readline()
        assert "serving on http://127.0.0.1:" in line, line + proc.stderr.read()
        url = line.split("serving on ")[1].split()[0].rstrip("/")
        with urllib.request.urlopen(url + "/api/health", timeout=30) as r:
            assert json.loads(r.read()) == {"ok": True}
        assert (tmp_path / "runs").is_dir()
        proc.send_signal(sig)
        out, _err = proc.communicate(timeout=30)
        assert proc.returncode == 0 and "stopped" in out
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()  # reaps the process and closes its pipes
