/* rcast gui: vanilla JavaScript, no build step, no network beyond this server.
   Forms are built from the server's /api/options (scenario Param specs, chassis fields, soils, treads,
   effects), so new registry entries appear without changes here. Plots and the animation are inline SVG. */
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"];
let OPTIONS = null;

// ------------------------------------------------------------------------------------------ helpers
function $(sel, root) { return (root || document).querySelector(sel); }

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "text") e.textContent = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children) if (c !== null && c !== undefined) e.append(c);
  return e;
}

function sv(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) if (v !== null && v !== undefined) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

/** Numbers as shown everywhere in the page: 6 significant digits (null = NaN or infinity in the library). */
function fmt(v) {
  if (v === null || v === undefined) return "nan";
  if (typeof v !== "number") return String(v);
  if (Number.isInteger(v) && Math.abs(v) < 1e15) return String(v);
  return String(Number(v.toPrecision(6)));
}

async function api(method, url, body) {
  const opt = { method, headers: {} };
  if (body !== undefined) { opt.headers["Content-Type"] = "application/json"; opt.body = JSON.stringify(body); }
  let resp;
  try { resp = await fetch(url, opt); }
  catch (e) { setServerStatus(false); throw new Error("The rcast gui server does not answer (" + e.message + ")."); }
  setServerStatus(true);
  const text = await resp.text();
  let data = null;
  try { data = JSON.parse(text); } catch (_) { /* not JSON */ }
  if (!resp.ok) throw new Error((data && data.error) || `HTTP ${resp.status}: ${text.slice(0, 200)}`);
  return data;
}

function setServerStatus(ok) { $("#server-status").textContent = ok ? "" : "server unreachable"; }

function showError(box, msg) {
  const b = typeof box === "string" ? $(box) : box;
  if (!msg) { b.hidden = true; b.textContent = ""; return; }
  b.textContent = msg; b.hidden = false;
}

async function readFile(input) {
  const f = input.files && input.files[0];
  if (!f) return null;
  return { name: f.name, text: await f.text() };
}

// ------------------------------------------------------------------------------------------ soil widget
/** A soil picker (library soils or an uploaded fit.json) plus KEY=VALUE overrides; getSpec() -> request. */
function soilWidget(root, prefix, errorBox) {
  const state = { upload: null };
  const select = el("select", { id: `${prefix}-soil-select`, "aria-label": "soil" });
  for (const s of OPTIONS.soils) select.append(el("option", { value: s, text: s }));
  if (OPTIONS.soils.includes("dry_sand")) select.value = "dry_sand";
  const file = el("input", { type: "file", id: `${prefix}-soil-file`, accept: ".json,.toml,application/json" });
  const over = el("input", { type: "text", id: `${prefix}-soil-overrides`, placeholder: "e.g. k_phi=1.2e6, cohesion=800" });
  const info = el("p", { class: "doc", id: `${prefix}-soil-info` });
  root.append(el("div", { class: "row" }, select, el("label", { class: "file", title: "a fit.json from rcast fit-soil, or a soil TOML" }, "upload fit.json / soil TOML ", file)),
              el("label", { class: "wide" }, "soil overrides (optional)", over), info);

  const spec = () => {
    const up = state.upload;
    const s = select.value === "__upload__" && up
      ? (/\.toml$/i.test(up.name) ? { soil_toml: up.text, filename: up.name } : { fit_json: up.text, filename: up.name })
      : { name: select.value };
    if (over.value.trim()) s.overrides = over.value;
    return s;
  };
  const describe = async () => {
    try {
      const d = await api("POST", "/api/soil/check", { soil: spec() });
      const p = d.params;
      info.textContent = `${d.name} (${d.origin}): n = ${fmt(p.n)}, k_c = ${fmt(p.k_c)}, k_phi = ${fmt(p.k_phi)}, ` +
        `c = ${fmt(p.cohesion)} Pa, phi = ${fmt(p.friction_angle_deg)} deg, K = ${fmt(p.shear_modulus)} m`;
      return true;
    } catch (e) { info.textContent = ""; showError(errorBox, e.message); return false; }
  };
  select.addEventListener("change", () => { showError(errorBox, null); describe(); });
  over.addEventListener("change", () => { showError(errorBox, null); describe(); });
  file.addEventListener("change", async () => {
    const f = await readFile(file);
    if (!f) return;
    showError(errorBox, null);
    const prev = { upload: state.upload, value: select.value };
    state.upload = f;
    let opt = select.querySelector('option[value="__upload__"]');
    if (!opt) { opt = el("option", { value: "__upload__" }); select.append(opt); }
    opt.textContent = `upload: ${f.name}`;
    select.value = "__upload__";
    if (!(await describe())) {   // invalid upload: keep the previous choice
      state.upload = prev.upload;
      if (!prev.upload) opt.remove(); else opt.textContent = `upload: ${prev.upload.name}`;
      select.value = prev.value === "__upload__" && !prev.upload ? OPTIONS.soils[0] : prev.value;
    }
    file.value = "";
  });
  describe();
  return { getSpec: spec, setDisabled: (d) => { select.disabled = d; file.disabled = d; over.disabled = d; } };
}

// ------------------------------------------------------------------------------------------ scenario tab
const chassis = { spec: { name: "rb_val" }, base: {}, specs: [], uploaded: null };

/** Build the override inputs for a chassis form ({field_specs, fields}) and fill them with its values. */
function fillChassisFields(form) {
  const box = $("#chassis-fields");
  if (form.field_specs) {
    chassis.specs = form.field_specs;
    box.innerHTML = "";
    for (const f of chassis.specs) {
      const title = f.key ? `${f.doc} (TOML key ${f.key})` : f.doc;
      const input = f.kind === "point"
        ? el("span", { class: "point" },
            el("input", { type: "text", id: `ov-${f.name}-x`, "aria-label": `${f.name} x`, title }),
            el("input", { type: "text", id: `ov-${f.name}-z`, "aria-label": `${f.name} z`, title }))
        : el("input", { type: "text", id: `ov-${f.name}`, title });
      const unit = f.unit ? ` [${f.unit}]` : "";
      const lab = el("label", { "data-field": f.name, title }, `${f.name}${unit}`, input, el("small", { text: f.key || "" }));
      lab.addEventListener("input", () => lab.classList.toggle("changed", fieldChanged(f)));
      box.append(lab);
    }
  }
  chassis.base = form.fields;
  for (const f of chassis.specs) {
    const v = form.fields[f.name];
    const vals = f.kind === "point" ? v : [v];
    fieldInputs(f).forEach((inp, i) => { inp.value = String(vals[i]); });
    $(`#chassis-fields label[data-field="${f.name}"]`).classList.remove("changed");
  }
}

function fieldInputs(f) {
  return f.kind === "point" ? [$(`#ov-${f.name}-x`), $(`#ov-${f.name}-z`)] : [$(`#ov-${f.name}`)];
}

function fieldChanged(f) {
  const base = chassis.base[f.name];
  if (base === undefined) return false;
  const vals = f.kind === "point" ? base : [base];
  return fieldInputs(f).some((inp, i) => inp.value.trim() !== String(vals[i]));
}

function chassisOverrides() {
  const out = {};
  for (const f of chassis.specs) {
    if (!fieldChanged(f)) continue;
    const vals = fieldInputs(f).map((i) => i.value.trim());
    out[f.name] = f.kind === "point" ? vals : vals[0];
  }
  return out;
}

function describeChassis(d) {
  $("#chassis-origin").textContent = `${d.origin}: '${d.name}' (${d.family}), total mass ${fmt(d.total_mass_kg)} kg`;
}

async function selectChassis(name) {
  showError("#sc-error", null);
  try {
    const d = await api("GET", `/api/chassis/${encodeURIComponent(name)}`);
    chassis.spec = { name };
    describeChassis(d);
    fillChassisFields(d);
  } catch (e) { showError("#sc-error", e.message); }
}

async function uploadChassis() {
  const f = await readFile($("#chassis-file"));
  $("#chassis-file").value = "";
  if (!f) return;
  showError("#sc-error", null);
  const spec = { toml: f.text, filename: f.name };
  try {
    const d = await api("POST", "/api/chassis/check", { chassis: spec });
    chassis.spec = spec;
    chassis.uploaded = { spec, form: d };
    const sel = $("#chassis-select");
    let opt = sel.querySelector('option[value="__upload__"]');
    if (!opt) { opt = el("option", { value: "__upload__" }); sel.append(opt); }
    opt.textContent = `upload: ${f.name}`;
    sel.value = "__upload__";
    describeChassis(d);
    fillChassisFields(d);
  } catch (e) { showError("#sc-error", e.message); }
}

let scSoil = null;

function currentScenario() { return OPTIONS.scenarios.find((s) => s.name === $("#scenario-select").value); }

function buildScenarioParams() {
  const sc = currentScenario();
  $("#scenario-description").textContent = sc.description;
  const box = $("#sc-params");
  box.innerHTML = "";
  for (const p of sc.params) {
    box.append(el("label", { "data-param": p.name, title: p.doc },
      `${p.name} [${p.unit}]`,
      el("input", { type: "text", id: `param-${p.name}`, value: String(p.default) }),
      el("small", { text: `${p.doc}; [${fmt(p.lo)}, ${fmt(p.hi)}]` })));
  }
  if (!sc.params.length) box.append(el("p", { class: "doc", text: "This scenario has no parameters." }));
  $("#sc-soil-fieldset").disabled = !sc.needs_soil;
  $("#sc-soil-note").textContent = sc.needs_soil ? "" : "(not used by this scenario)";
}

async function runScenario() {
  showError("#sc-error", null);
  const sc = currentScenario();
  const params = {};
  for (const p of sc.params) params[p.name] = $(`#param-${p.name}`).value.trim();
  const payload = { kind: "scenario", scenario: sc.name, chassis: chassis.spec, overrides: chassisOverrides(), params };
  if (sc.needs_soil) payload.soil = scSoil.getSpec();
  await submitRun(payload, "#sc-run", "#sc-error", $("#sc-view"));
}

// ------------------------------------------------------------------------------------------ testbed tab
let tbSoil = null;

function buildTestbed() {
  const sel = $("#tb-tread");
  for (const t of OPTIONS.treads) sel.append(el("option", { value: t.id, text: t.id }));
  sel.append(el("option", { value: "custom", text: "custom wheel" }));
  sel.value = "g9_straight";
  const doc = () => {
    const t = OPTIONS.treads.find((x) => x.id === sel.value);
    $("#tb-custom").hidden = sel.value !== "custom";
    $("#tb-tread-doc").textContent = t ? `r = ${fmt(t.radius_m)} m, b = ${fmt(t.width_m)} m, ${fmt(t.grouser_count)} grousers ` +
      `of ${fmt(t.grouser_height_m)} m at ${fmt(t.grouser_angle_deg)} deg, ${t.rim_profile} rim` : "make_wheel(radius, width, ...)";
  };
  sel.addEventListener("change", doc);
  doc();
  const box = $("#tb-effects");
  box.append(el("span", { class: "doc", text: "effects:" }));
  for (const e of OPTIONS.effects) {
    box.append(el("label", { title: e.summary },
      el("input", { type: "checkbox", value: e.name, checked: e.name === "grouser_thrust" }), " " + e.name));
  }
  tbSoil = soilWidget($("#tb-soil"), "tb", "#tb-error");
}

async function runTestbed() {
  showError("#tb-error", null);
  const tid = $("#tb-tread").value;
  const tread = tid === "custom" ? {
    id: "custom", radius: $("#tb-radius").value, width: $("#tb-width").value, grouser_count: $("#tb-grousers").value,
    grouser_height: $("#tb-grouser-height").value, grouser_angle_deg: $("#tb-grouser-angle").value,
    rim_profile: $("#tb-rim").value } : { id: tid };
  const effects = [...document.querySelectorAll("#tb-effects input:checked")].map((i) => i.value);
  const payload = { kind: "testbed", soil: tbSoil.getSpec(), tread, load_N: $("#tb-load").value.trim(),
                    slips: $("#tb-slips").value, effects, mode: $("#tb-mode").value };
  await submitRun(payload, "#tb-run", "#tb-error", $("#tb-view"));
}

// ------------------------------------------------------------------------------------------ running
const watchers = new Map();  // view element -> token of its current poll loop

async function submitRun(payload, button, errorBox, view) {
  const btn = $(button);
  btn.disabled = true;  // until the server has accepted (validated) the run; later runs queue behind it
  let rec;
  try { rec = await api("POST", "/api/runs", payload); }
  catch (e) { showError(errorBox, e.message); return; }
  finally { btn.disabled = false; }
  await watch(rec.id, view, errorBox);
}

async function watch(id, view, errorBox) {
  const token = Symbol(id);
  watchers.set(view, token);
  view.innerHTML = "";
  const label = el("span", { class: "run-status", text: "queued" });
  const bar = el("progress", { max: "1", value: "0" });
  view.append(el("h3", { text: "Run " + id }), el("div", { class: "status-line" }, bar, label));
  for (;;) {
    let rec;
    try { rec = await api("GET", `/api/runs/${id}`); }
    catch (e) { label.textContent = e.message; await sleep(1000); if (watchers.get(view) !== token) return; continue; }
    if (watchers.get(view) !== token) return;
    const p = rec.progress || { done: 0, total: 1 };
    bar.max = p.total; bar.value = p.done;
    if (rec.status === "queued") label.textContent = `queued (position ${rec.queue_position || "?"})`;
    else if (rec.status === "running") {
      const secs = rec.started ? Math.max(0, (Date.now() - Date.parse(rec.started)) / 1000).toFixed(0) : "?";
      label.textContent = (p.done ? `running: ${p.done} / ${p.total}` : "running: compiling / first step") + ` · ${secs} s`;
    }
    if (rec.status === "done") { renderResult(view, rec); refreshRuns(); return; }
    if (rec.status === "error") {
      view.innerHTML = "";
      view.append(el("h3", { text: rec.title }), el("p", { class: "status-error", text: "The run failed." }));
      showError(errorBox, rec.error);
      refreshRuns();
      return;
    }
    await sleep(250);
  }
}

function sleep(ms) { return new Promise((r) => setTimeout(r, ms)); }

// ------------------------------------------------------------------------------------------ results
/** Name of the series that equals the series axis 't' (e.g. 'slip'), else 't'. */
function axisName(series) {
  const t = series.t || [];
  for (const [k, v] of Object.entries(series)) {
    if (k === "t" || !Array.isArray(v) || v.length !== t.length || Array.isArray(v[0])) continue;
    if (v.every((x, i) => x === t[i])) return k;
  }
  return "t";
}

function columnsOf(series) {
  // [[name, values]] of all series except t and the axis, 2-D arrays split into name[j]
  const ax = axisName(series);
  const out = [];
  for (const [k, v] of Object.entries(series)) {
    if (k === "t" || k === ax || !Array.isArray(v)) continue;
    if (Array.isArray(v[0])) for (let j = 0; j < v[0].length; j++) out.push([`${k}[${j}]`, v.map((r) => r[j])]);
    else out.push([k, v]);
  }
  return out;
}

function downloadLinks(rec) {
  const d = el("div", { class: "downloads" });
  const add = (file, label) => d.append(el("a", { href: `/api/runs/${rec.id}/${file}`, download: `${rec.id}_${file}`, text: label }));
  if (rec.status === "done") { add("results.csv", "results.csv"); add("results.json", "results.json"); }
  add("inputs.json", "inputs.json");
  if (rec.chassis_toml || rec.has_chassis_toml) add("config.toml", "chassis config.toml");
  if (rec.soil_toml || rec.has_soil_toml) add("soil.toml", "soil.toml");
  return d;
}

function metricsTable(metrics) {
  const t = el("table", { class: "metrics" }, el("thead", {}, el("tr", {}, el("th", { text: "metric" }), el("th", { class: "num", text: "value" }))));
  const tb = el("tbody");
  for (const [k, v] of Object.entries(metrics || {})) {
    tb.append(el("tr", { "data-metric": k }, el("td", { text: k }), el("td", { class: "value", text: fmt(v) })));
  }
  t.append(tb);
  return t;
}

function dataTable(series) {
  const ax = axisName(series);
  const cols = [[ax, series.t || []], ...columnsOf(series)];
  const t = el("table", { class: "data" });
  t.append(el("thead", {}, el("tr", {}, ...cols.map(([k]) => el("th", { class: "num", text: k })))));
  const tb = el("tbody");
  const n = (series.t || []).length;
  for (let i = 0; i < n; i++) {
    tb.append(el("tr", {}, ...cols.map(([k, v]) => el("td", { class: "num", "data-col": k, text: fmt(v[i]) }))));
  }
  t.append(tb);
  return t;
}

/** Labels of the columns of a 2-D series: wheel names where the frames list as many wheels, else [j]. */
function columnLabels(res, n) {
  const fr = res.frames;
  if (fr && fr.wheel_bodies && fr.wheel_bodies.length === n) return fr.wheel_bodies.map((b) => String(fr.body_names[b]).replace(/^wheel_/, ""));
  return Array.from({ length: n }, (_, j) => `[${j}]`);
}

function renderResult(view, rec, opts) {
  opts = opts || {};
  view.innerHTML = "";
  const res = rec.result || { metrics: {}, series: {} };
  view.append(el("h3", { class: "run-title", text: (opts.label ? opts.label + ": " : "") + rec.title }),
              el("p", { class: "doc", text: `run ${rec.id} · ${rec.created} · ${fmt(rec.wall_time_s)} s` }));
  if (res.flag) view.append(el("div", { class: "flag", text: "Flag: " + res.flag }));
  view.append(metricsTable(res.metrics), downloadLinks(rec));
  if (res.frames) view.append(renderAnimation(res.frames, axisName(res.series)));
  const plots = el("div", { class: "plots" });
  const ax = axisName(res.series);
  for (const [k, v] of Object.entries(res.series)) {
    if (k === "t" || k === ax) continue;
    const labels = Array.isArray(v[0]) ? columnLabels(res, v[0].length) : [];
    const lines = Array.isArray(v[0])
      ? v[0].map((_, j) => ({ label: labels[j], y: v.map((r) => r[j]) }))
      : [{ label: k, y: v }];
    plots.append(plot(k, ax, res.series.t, lines));
  }
  view.append(plots);
  const n = (res.series.t || []).length;
  const det = el("details", { class: "data-details", open: n <= 40 && !opts.compact }, el("summary", { text: `data (${n} rows)` }), dataTable(res.series));
  view.append(det);
}

// ------------------------------------------------------------------------------------------ plotting
/** Ticks over [lo, hi]; ``extend``: widen the range to whole steps (the y axes). */
function niceTicks(lo, hi, n, extend) {
  if (!isFinite(lo) || !isFinite(hi)) { lo = 0; hi = 1; }
  if (!(hi > lo)) { const d = Math.abs(lo) > 0 ? Math.abs(lo) * 0.1 : 1; lo -= d; hi += d; }
  const raw = (hi - lo) / (n || 5);
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const e = raw / mag;
  const step = mag * (e >= 7.5 ? 10 : e >= 3.5 ? 5 : e >= 1.5 ? 2 : 1);
  if (extend) { lo = Math.floor(lo / step + 1e-9) * step; hi = Math.ceil(hi / step - 1e-9) * step; }
  const ticks = [];
  for (let k = Math.ceil(lo / step - 1e-9); k * step <= hi + step * 1e-9; k++) ticks.push(k === 0 ? 0 : k * step);
  return { lo, hi, ticks };
}

function tickText(v) { return String(Number(v.toPrecision(4))); }

/** An SVG line plot: lines = [{label, y, dash}] against x (null values break the line). */
function plot(name, xLabel, x, lines) {
  const legend = lines.length > 1 ? 30 + 6 * Math.max(...lines.map((l) => String(l.label).length)) : 0;
  const H = 235, L = 60, R = 10 + legend, T = 22, B = 36, W = 360 + legend;  // the legend sits right of the axes
  const svg = sv("svg", { class: "plot", width: W, height: H, viewBox: `0 0 ${W} ${H}`, "data-series": name });
  const fin = (v) => typeof v === "number" && isFinite(v);
  const xs = x.filter(fin), ys = lines.flatMap((l) => l.y.filter(fin));
  const xr = niceTicks(Math.min(...xs), Math.max(...xs), 5, false);
  const yr = niceTicks(Math.min(...ys), Math.max(...ys), 5, true);
  const x0 = xr.lo, x1 = xr.hi, y0 = yr.lo, y1 = yr.hi;
  const px = (v) => L + (v - x0) / (x1 - x0) * (W - L - R);
  const py = (v) => H - B - (v - y0) / (y1 - y0) * (H - T - B);
  sv("text", { x: L, y: 14, class: "title" }, svg).textContent = name;
  const axes = sv("g", { stroke: "#c9ced8", "stroke-width": 1 }, svg);
  for (const t of xr.ticks) {
    sv("line", { x1: px(t), x2: px(t), y1: T, y2: H - B, stroke: "#eef0f3" }, axes);
    sv("text", { x: px(t), y: H - B + 13, "text-anchor": "middle", stroke: "none" }, svg).textContent = tickText(t);
  }
  for (const t of yr.ticks) {
    sv("line", { x1: L, x2: W - R, y1: py(t), y2: py(t), stroke: "#eef0f3" }, axes);
    sv("text", { x: L - 4, y: py(t) + 3, "text-anchor": "end" }, svg).textContent = tickText(t);
  }
  sv("rect", { x: L, y: T, width: W - L - R, height: H - T - B, fill: "none", stroke: "#b8bfcc" }, svg);
  sv("text", { x: (L + W - R) / 2, y: H - 4, "text-anchor": "middle" }, svg).textContent = xLabel;
  lines.forEach((l, li) => {
    const color = l.color || COLORS[li % COLORS.length];
    let seg = [];
    const flush = () => {
      if (seg.length) sv("polyline", { points: seg.join(" "), fill: "none", stroke: color, "stroke-width": 1.6,
        "stroke-dasharray": l.dash || null, "data-label": l.label }, svg);
      if (seg.length === 1) sv("circle", { cx: seg[0].split(",")[0], cy: seg[0].split(",")[1], r: 2, fill: color }, svg);
      seg = [];
    };
    for (let i = 0; i < x.length; i++) {
      if (fin(x[i]) && fin(l.y[i])) seg.push(`${px(x[i]).toFixed(2)},${py(l.y[i]).toFixed(2)}`); else flush();
    }
    flush();
    if (legend) {
      const lx = W - legend + 4, ly = T + 8 + 12 * li;
      sv("line", { x1: lx, x2: lx + 16, y1: ly - 3, y2: ly - 3, stroke: color, "stroke-width": 2, "stroke-dasharray": l.dash || null }, svg);
      sv("text", { x: lx + 20, y: ly, class: "legend" }, svg).textContent = l.label;
    }
  });
  return svg;
}

// ------------------------------------------------------------------------------------------ animation
/** Side view (x-z) of the left side: links body -> parent, wheel circles, terrain polyline; F frames. */
function renderAnimation(fr, axisLabel) {
  const names = fr.body_names, F = fr.t.length, r = fr.wheel_radius;
  const sel = names.map((n, i) => (n === "chassis" || n.endsWith("_left")) ? i : -1).filter((i) => i >= 0);
  const inSel = new Set(sel), wheels = fr.wheel_bodies.filter((i) => inSel.has(i));
  let xmin = Infinity, xmax = -Infinity, zmin = Infinity, zmax = -Infinity;
  for (const f of fr.body_xyz) for (const i of sel) {
    const p = f[i];
    if (!p || p[0] === null || p[2] === null) continue;
    xmin = Math.min(xmin, p[0]); xmax = Math.max(xmax, p[0]); zmin = Math.min(zmin, p[2]); zmax = Math.max(zmax, p[2]);
  }
  const terr = (fr.terrain_xz || []).filter((p) => p[0] !== null && p[1] !== null);
  for (let k = 0; k + 1 < terr.length; k++) {  // terrain heights inside the rover's x range
    const [ax, az] = terr[k], [bx, bz] = terr[k + 1];
    if (bx < xmin - 2 * r || ax > xmax + 2 * r) continue;
    const at = (x) => (bx === ax ? az : az + (bz - az) * (Math.min(Math.max(x, ax), bx) - ax) / (bx - ax));
    for (const x of [Math.max(ax, xmin - 2 * r), Math.min(bx, xmax + 2 * r)]) { zmin = Math.min(zmin, at(x)); zmax = Math.max(zmax, at(x)); }
  }
  const pad = 2 * r + 0.05 * Math.max(xmax - xmin, zmax - zmin, 0.1);
  xmin -= pad; xmax += pad; zmin -= pad; zmax += pad;
  const svg = sv("svg", { class: "animation", viewBox: `${xmin} ${-zmax} ${xmax - xmin} ${zmax - zmin}`,
                         preserveAspectRatio: "xMidYMid meet", "data-frames": F });
  if (terr.length) {
    const pts = terr.map((p) => `${p[0]},${-p[1]}`);
    const big = 10 * (zmax - zmin) + 1;
    sv("polygon", { points: [...pts, `${terr.at(-1)[0]},${-zmin + big}`, `${terr[0][0]},${-zmin + big}`].join(" "),
                    fill: "#e2cfa3", stroke: "none", class: "terrain-fill" }, svg);
    sv("polyline", { points: pts.join(" "), fill: "none", stroke: "#8a6d3b", "stroke-width": 2,
                     "vector-effect": "non-scaling-stroke", class: "terrain" }, svg);
  }
  const links = sel.filter((i) => inSel.has(fr.parents[i]) && fr.parents[i] !== i).map((i) => [i, fr.parents[i],
    sv("line", { stroke: "#2f4a7a", "stroke-width": 3, "stroke-linecap": "round", "vector-effect": "non-scaling-stroke", class: "link" }, svg)]);
  const circles = wheels.map((i) => [i, sv("circle", { r, fill: "rgba(60,60,60,0.25)", stroke: "#333", "stroke-width": 2,
    "vector-effect": "non-scaling-stroke", class: "wheel", "data-body": names[i] }, svg)]);
  const ci = names.indexOf("chassis");
  const body = ci >= 0 ? sv("circle", { r: r * 0.35, fill: "#d08a2e", class: "chassis" }, svg) : null;
  const label = el("span", { class: "anim-label" });
  const slider = el("input", { type: "range", min: "0", max: String(F - 1), value: "0", class: "anim-slider", "aria-label": "frame" });
  const play = el("button", { type: "button", class: "small anim-play", text: "pause" });
  const draw = (f) => {
    const P = fr.body_xyz[f];
    for (const [i, p, line] of links) {
      line.setAttribute("x1", P[i][0]); line.setAttribute("y1", -P[i][2]); line.setAttribute("x2", P[p][0]); line.setAttribute("y2", -P[p][2]);
    }
    for (const [i, c] of circles) { c.setAttribute("cx", P[i][0]); c.setAttribute("cy", -P[i][2]); }
    if (body) { body.setAttribute("cx", P[ci][0]); body.setAttribute("cy", -P[ci][2]); }
    slider.value = String(f);
    label.textContent = `frame ${f + 1} / ${F} · ${axisLabel} = ${fmt(fr.t[f])}`;
    svg.setAttribute("data-frame", f);
  };
  let frame = 0, playing = F > 1, shown = false;
  const timer = setInterval(() => {
    if (!svg.isConnected) { if (shown) clearInterval(timer); return; }  // stop once the view is replaced
    shown = true;
    if (playing) { frame = (frame + 1) % F; draw(frame); }
  }, Math.max(60, Math.min(400, 4000 / Math.max(F, 1))));
  slider.addEventListener("input", () => { frame = Number(slider.value); draw(frame); });
  play.addEventListener("click", () => { playing = !playing; play.textContent = playing ? "pause" : "play"; });
  draw(0);
  return el("div", { class: "anim" }, el("div", { class: "doc", text: "Side view, left side (x forward, z up) [m]" }), svg,
            el("div", { class: "anim-controls" }, play, slider, label));
}

// ------------------------------------------------------------------------------------------ runs tab
async function refreshRuns() {
  let data;
  try { data = await api("GET", "/api/runs"); showError("#runs-error", null); }
  catch (e) { showError("#runs-error", e.message); return; }
  const tb = $("#runs-table tbody");
  const keepA = (document.querySelector('input[name="cmp-a"]:checked') || {}).value;
  const keepB = (document.querySelector('input[name="cmp-b"]:checked') || {}).value;
  tb.innerHTML = "";
  for (const r of data.runs) {
    const done = r.status === "done";
    const radio = (name, keep) => el("input", { type: "radio", name, value: r.id, disabled: !done, checked: keep === r.id, "aria-label": `${name} ${r.id}` });
    tb.append(el("tr", { "data-run-id": r.id },
      el("td", {}, radio("cmp-a", keepA)), el("td", {}, radio("cmp-b", keepB)),
      el("td", { class: "nowrap", text: (r.created || "").replace("T", " ").replace("Z", "") }),
      el("td", {}, el("a", { href: "#", class: "view-run", text: r.title, onclick: (ev) => { ev.preventDefault(); viewRun(r.id); } })),
      el("td", { class: `status-${r.status}`, text: r.status + (r.flag ? " (flagged)" : ""), title: r.error || r.flag || "" }),
      el("td", { class: "num", text: r.wall_time_s === null ? "" : fmt(r.wall_time_s) }),
      el("td", {}, downloadLinks(r)),
      el("td", {}, done || r.status === "error" ? el("button", { type: "button", class: "small", text: "delete",
        onclick: async () => { try { await api("DELETE", `/api/runs/${r.id}`); refreshRuns(); } catch (e) { showError("#runs-error", e.message); } } }) : null)));
  }
  if (!data.runs.length) tb.append(el("tr", {}, el("td", { colspan: "8", class: "doc", text: "No runs yet." })));
}

async function viewRun(id) {
  showError("#runs-error", null);
  const view = $("#run-detail");
  try {
    const rec = await api("GET", `/api/runs/${id}`);
    if (rec.status === "done") renderResult(view, rec);
    else if (rec.status === "error") { view.innerHTML = ""; view.append(el("h3", { text: rec.title })); showError("#runs-error", rec.error); }
    else watch(id, view, "#runs-error");
  } catch (e) { showError("#runs-error", e.message); }
}

async function compareRuns() {
  showError("#runs-error", null);
  const a = (document.querySelector('input[name="cmp-a"]:checked') || {}).value;
  const b = (document.querySelector('input[name="cmp-b"]:checked') || {}).value;
  if (!a || !b) { showError("#runs-error", "Pick a finished run in column A and one in column B to compare them."); return; }
  const view = $("#run-detail");
  try {
    const [A, B] = await Promise.all([api("GET", `/api/runs/${a}`), api("GET", `/api/runs/${b}`)]);
    view.innerHTML = "";
    view.append(el("h3", { text: "Comparison" }));
    // metrics side by side
    const ma = A.result.metrics, mb = B.result.metrics;
    const keys = [...new Set([...Object.keys(ma), ...Object.keys(mb)])];
    const t = el("table", { class: "metrics compare-metrics" }, el("thead", {}, el("tr", {},
      el("th", { text: "metric" }), el("th", { class: "num", text: "A" }), el("th", { class: "num", text: "B" }), el("th", { class: "num", text: "B - A" }))));
    const tb = el("tbody");
    for (const k of keys) {
      const va = ma[k], vb = mb[k];
      const d = typeof va === "number" && typeof vb === "number" ? vb - va : undefined;
      tb.append(el("tr", { "data-metric": k }, el("td", { text: k }), el("td", { class: "value", "data-run": "A", text: fmt(va) }),
        el("td", { class: "value", "data-run": "B", text: fmt(vb) }), el("td", { class: "value", text: d === undefined ? "" : fmt(d) })));
    }
    t.append(tb);
    view.append(t);
    // overlaid plots of the series both runs have (A solid, B dashed)
    const sa = A.result.series, sb = B.result.series, axa = axisName(sa), axb = axisName(sb);
    const over = el("div", { class: "plots overlay" });
    if (axa === axb) {
      for (const k of Object.keys(sa)) {
        if (k === "t" || k === axa || !(k in sb)) continue;
        const split = (v, tag, dash) => Array.isArray(v[0]) ? v[0].map((_, j) => ({ label: `${tag}[${j}]`, y: v.map((r) => r[j]), dash, color: COLORS[j % COLORS.length] }))
          : [{ label: tag, y: v, dash, color: tag === "A" ? COLORS[0] : COLORS[1] }];
        // a shared x: plot A and B on their own x by padding into one plot per run axis
        const xs = [...sa.t, null, ...sb.t];
        const la = split(sa[k], "A", null).map((l) => ({ ...l, y: [...l.y, null, ...sb.t.map(() => null)] }));
        const lb = split(sb[k], "B", "5,3").map((l) => ({ ...l, y: [...sa.t.map(() => null), null, ...l.y] }));
        over.append(plot(k, axa, xs, [...la, ...lb]));
      }
    }
    if (over.childNodes.length) view.append(el("p", { class: "doc", text: "Overlay: A solid, B dashed." }), over);
    const grid = el("div", { class: "compare" });
    const ca = el("div", { class: "cmp-a" }), cb = el("div", { class: "cmp-b" });
    grid.append(ca, cb);
    view.append(grid);
    renderResult(ca, A, { label: "A", compact: true });
    renderResult(cb, B, { label: "B", compact: true });
  } catch (e) { showError("#runs-error", e.message); }
}

// ------------------------------------------------------------------------------------------ start
function showTab(name) {
  for (const b of document.querySelectorAll(".tab")) b.classList.toggle("active", b.dataset.tab === name);
  for (const s of document.querySelectorAll(".tab-page")) s.hidden = s.id !== `tab-${name}`;
  if (name === "runs") refreshRuns();
}

async function init() {
  for (const b of document.querySelectorAll(".tab")) b.addEventListener("click", () => showTab(b.dataset.tab));
  try { OPTIONS = await api("GET", "/api/options"); }
  catch (e) { showError("#sc-error", e.message); return; }
  const ss = $("#scenario-select");
  for (const s of OPTIONS.scenarios) ss.append(el("option", { value: s.name, text: `${s.title} (${s.name})` }));
  ss.addEventListener("change", () => { showError("#sc-error", null); buildScenarioParams(); });
  buildScenarioParams();
  $("#runs-dir").textContent = `kept in ${OPTIONS.runs_dir}`;
  const cs = $("#chassis-select");
  for (const c of OPTIONS.chassis) cs.append(el("option", { value: c, text: c }));
  cs.addEventListener("change", () => {
    if (cs.value === "__upload__") {
      showError("#sc-error", null);
      chassis.spec = chassis.uploaded.spec; describeChassis(chassis.uploaded.form); fillChassisFields(chassis.uploaded.form);
    } else selectChassis(cs.value);
  });
  $("#chassis-file").addEventListener("change", uploadChassis);
  $("#chassis-reset").addEventListener("click", () => fillChassisFields({ fields: chassis.base }));
  if (OPTIONS.chassis.length) { cs.value = OPTIONS.chassis.includes("rb_val") ? "rb_val" : OPTIONS.chassis[0]; await selectChassis(cs.value); }
  scSoil = soilWidget($("#sc-soil"), "sc", "#sc-error");
  buildTestbed();
  $("#sc-run").addEventListener("click", runScenario);
  $("#tb-run").addEventListener("click", runTestbed);
  $("#runs-refresh").addEventListener("click", refreshRuns);
  $("#cmp-go").addEventListener("click", compareRuns);
  document.body.setAttribute("data-ready", "1");
}

init();
