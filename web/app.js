// slopesteer's web page: every number on it comes from the public HTTP API (the same calls a
// front-end would make; see /docs/ for the OpenAPI document). No framework, no build step.
"use strict";

const $ = (id) => document.getElementById(id);
const TRACKS = ["front_inner", "front_outer", "rear_inner", "rear_outer"];
const COLOURS = { ok: "#2e7d32", tip_lateral: "#6a1b9a", tip_pitch: "#ad1457", slide: "#e65100",
  steer_angle_limit: "#1565c0", steer_pressure: "#00838f", no_convergence: "#555", none: "#2e7d32" };
const state = { presets: null, charts: {}, last: {}, map: null, route: [] };
window.slopesteer = state; // for the curious (and the browser tests): the last answers

function chart(id) {
  if (!state.charts[id]) state.charts[id] = echarts.init($(id), null, { renderer: "canvas" });
  return state.charts[id];
}
window.addEventListener("resize", () => Object.values(state.charts).forEach((c) => c.resize()));

// ---- the API ----
// Every call goes through here: the service's own origin, and the API key when one is given.
function call(path, init) {
  init = init || {};
  const key = $("api-key") && $("api-key").value;
  if (key) init.headers = Object.assign({}, init.headers, { "x-api-key": key });
  return fetch(path, init);
}
async function postJson(path, body, accept) {
  return call(path, { method: "POST", headers: { "content-type": "application/json",
    accept: accept || "application/json" }, body: JSON.stringify(body) });
}
async function answer(r) {
  const text = await r.text();
  let json = null;
  try { json = JSON.parse(text); } catch (_) { json = { error: "internal", message: text, violations: [] }; }
  return { ok: r.ok, status: r.status, json };
}

// The violation's message next to the input it names (docs/api.md error shape).
function clearErrors(box) {
  $(box).replaceChildren();
  document.querySelectorAll(".field-error").forEach((e) => { e.classList.remove("field-error"); e.removeAttribute("aria-invalid"); });
}
function showError(box, err) {
  const out = $(box);
  const violations = (err && err.violations) || [];
  if (!violations.length) {
    const p = document.createElement("p");
    p.textContent = `${err.error || "error"}: ${err.message || ""}`;
    out.append(p);
  }
  for (const v of violations) {
    const p = document.createElement("p");
    p.dataset.field = v.field;
    p.textContent = `${v.field}: ${v.reason}`;
    out.append(p);
    const input = document.querySelector(`[name="${CSS.escape(v.field)}"]`);
    if (input) { input.classList.add("field-error"); input.setAttribute("aria-invalid", "true"); }
  }
}

// ---- presets and the shared inputs ----
async function loadPresets() {
  const r = await call("/v1/presets");
  if (!r.ok) { clearErrors("common-errors"); showError("common-errors", (await answer(r)).json); return false; }
  clearErrors("common-errors");
  state.presets = await r.json();
  ["vehicle-preset", "soil-preset", "model-preset"].forEach((id) => $(id).replaceChildren());
  const fill = (id, kind, dflt) => {
    const sel = $(id);
    for (const name of Object.keys(state.presets[kind]).sort()) {
      const o = document.createElement("option");
      o.value = o.textContent = name;
      if (name === dflt) o.selected = true;
      sel.append(o);
    }
  };
  fill("vehicle-preset", "vehicle", "bv206_class");
  fill("soil-preset", "soil", "dry_sand");
  fill("model-preset", "model", "paper");
  return true;
}
const num = (id) => { const v = $(id).value.trim(); return v === "" ? null : Number(v); };
function vehicle() { return state.presets.vehicle[$("vehicle-preset").value]; }
function model(forceSlipLaw) {
  const m = { preset: $("model-preset").value };
  if ($("shear-law").value) m.shear_law = $("shear-law").value;
  if ($("closure").value) m.closure = $("closure").value;
  if (forceSlipLaw) {
    const law = m.shear_law || state.presets.model[m.preset].shear_law;
    if (law === "coulomb") m.shear_law = "fjh";
  }
  return m;
}
function solveRequest() {
  const op = { heading_deg: num("heading"), speed_m_per_s: num("speed"), turn: $("turn").value };
  op[$("steer-mode").value] = num("steer-value");
  return {
    vehicle: { preset: $("vehicle-preset").value },
    terrain: { slope_deg: num("slope"), soil: { preset: $("soil-preset").value } },
    operating_point: op,
    model: model(false),
  };
}
const kN = (n) => (n === undefined ? "–" : (n / 1000).toFixed(2));

// ---- Solve ----
async function solve(ev) {
  ev && ev.preventDefault();
  clearErrors("solve-errors");
  const r = await answer(await postJson("/v1/solve", solveRequest()));
  if (!r.ok) { $("solve-answer").hidden = true; showError("solve-errors", r.json); return; }
  const a = r.json;
  state.last.solve = a;
  $("solve-answer").hidden = false;
  const st = $("solve-status");
  st.textContent = a.status;
  st.className = a.feasible ? "ok" : "bad";
  $("solve-limit").textContent = a.feasible ? "none" : a.status;
  const p = a.vehicle.steering_pressure_pa;
  $("solve-pressure").textContent = p === undefined ? "–" : (p / 1e6).toFixed(3);
  $("solve-traction").textContent = kN(a.vehicle.total_tractive_force_n);
  margins(a.margins);
  topView(a);
  trackBars(a);
  pressures(a);
}

function margins(m) {
  const v = vehicle();
  const scale = { min_load_ratio: 1, friction_reserve: 1, slope_friction_margin: 1,
    pitch_margin_m: v.track.contact_length_m / 2, lateral_reserve_m: v.track.gauge_m / 2,
    pressure_margin_pa: v.steering.max_pressure_pa };
  const unit = { pitch_margin_m: "m", lateral_reserve_m: "m", pressure_margin_pa: "Pa" };
  const box = $("solve-margins");
  box.replaceChildren();
  for (const [k, val] of Object.entries(m)) {
    const label = document.createElement("label");
    const meter = document.createElement("meter");
    meter.min = 0; meter.max = scale[k] || 1; meter.low = (scale[k] || 1) * 0.15; meter.optimum = scale[k] || 1;
    meter.value = Math.max(0, val);
    const text = document.createElement("span");
    text.textContent = `${k.replace(/_/g, " ")}: ${Math.abs(val) >= 1000 ? val.toExponential(2) : val.toFixed(3)} ${unit[k] || ""}`;
    label.append(text, meter);
    box.append(label);
  }
}

// The vehicle from above, to scale, in the front unit's axes (x right, y forward).
function topView(a) {
  const v = vehicle();
  const L = v.track.contact_length_m, B = v.track.gauge_m, w = v.track.width_m;
  const l1 = v.front.joint_distance_m, l2 = v.rear.joint_distance_m;
  const beta = (a.vehicle.articulation_deg || 0) * Math.PI / 180;
  // Rear unit axes: rotated by −β about the joint (ψ2 = ψ1 − β).
  const rear = (x, y) => {
    const jx = 0, jy = -l1, c = Math.cos(-beta), s = Math.sin(-beta);
    const yy = y - l2; // rear centre is l2 behind the joint
    return [jx + c * x - s * yy, jy + s * x + c * yy];
  };
  const front = (x, y) => [x, y];
  const units = [front, rear];
  const svg = $("topview");
  const parts = [];
  const pts = [];
  const poly = (f, corners, attrs) => {
    const p = corners.map(([x, y]) => f(x, y));
    p.forEach((q) => pts.push(q));
    parts.push(`<polygon points="${p.map(([x, y]) => `${x.toFixed(3)},${(-y).toFixed(3)}`).join(" ")}" ${attrs}/>`);
  };
  units.forEach((f, k) => {
    const yc = k === 0 ? 0 : 0; // each unit's own centre
    poly(f, [[-B / 2 - w / 2, yc + L / 2], [B / 2 + w / 2, yc + L / 2], [B / 2 + w / 2, yc - L / 2], [-B / 2 - w / 2, yc - L / 2]],
      `fill="${k === 0 ? "#cfe3f7" : "#e3ecd1"}" stroke="#456" stroke-width="0.03"`);
    for (const side of [-1, 1]) {
      const x0 = side * B / 2;
      poly(f, [[x0 - w / 2, L / 2], [x0 + w / 2, L / 2], [x0 + w / 2, -L / 2], [x0 - w / 2, -L / 2]], `fill="#333" opacity="0.75"`);
    }
  });
  const [jx, jy] = [0, -l1];
  const [rx, ry] = rear(0, 0);
  parts.push(`<line x1="0" y1="${L / 2}" x2="${jx}" y2="${-jy}" stroke="#456" stroke-width="0.12"/>`);
  const [rfx, rfy] = rear(0, L / 2);
  parts.push(`<line x1="${rfx}" y1="${-rfy}" x2="${jx}" y2="${-jy}" stroke="#456" stroke-width="0.12"/>`);
  parts.push(`<circle cx="${jx}" cy="${-jy}" r="0.1" fill="#000"/><circle cx="0" cy="0" r="0.06" fill="#456"/><circle cx="${rx}" cy="${-ry}" r="0.06" fill="#456"/>`);
  // Tracks: inner is the turn side (left turn: inner is left, x < 0).
  const leftTurn = $("turn").value !== "right";
  const fmax = Math.max(1, ...a.tracks.map((t) => Math.abs(t.tractive_force_n || 0)));
  a.tracks.forEach((t, i) => {
    const f = units[i < 2 ? 0 : 1];
    const inner = i % 2 === 0;
    const x0 = (inner === leftTurn ? -1 : 1) * B / 2;
    const len = 1.2 * (t.tractive_force_n || 0) / fmax;
    const [ax, ay] = f(x0, 0), [bx, by] = f(x0, len);
    parts.push(`<line x1="${ax}" y1="${-ay}" x2="${bx}" y2="${-by}" stroke="${len >= 0 ? "#2e7d32" : "#c62828"}" stroke-width="0.08" marker-end="url(#arrow)"/>`);
    if (t.ic_lateral_offset_m !== undefined) {
      const [cx, cy] = f(x0 + t.ic_lateral_offset_m, t.ic_longitudinal_offset_m || 0);
      parts.push(`<text x="${cx}" y="${-cy}" font-size="0.35" text-anchor="middle" dominant-baseline="central" fill="#b71c1c">×</text>`);
    }
  });
  const u = a.units[0];
  let centre = null;
  if (u && u.turning_centre_lateral_m !== undefined) {
    centre = [u.turning_centre_lateral_m, u.ic_longitudinal_offset_m || 0];
    if (Math.hypot(...centre) < 40) pts.push(centre);
    parts.push(`<line x1="0" y1="0" x2="${centre[0]}" y2="${-centre[1]}" stroke="#999" stroke-dasharray="0.2 0.15" stroke-width="0.03"/>`);
    parts.push(`<circle cx="${centre[0]}" cy="${-centre[1]}" r="0.15" fill="#f9a825" stroke="#000" stroke-width="0.03"/>`);
  }
  const xs = pts.map((p) => p[0]), ys = pts.map((p) => -p[1]);
  const x0 = Math.min(...xs) - 1, x1 = Math.max(...xs) + 1, y0 = Math.min(...ys) - 1, y1 = Math.max(...ys) + 1;
  svg.setAttribute("viewBox", `${x0} ${y0} ${x1 - x0} ${y1 - y0}`);
  svg.innerHTML = `<defs><marker id="arrow" viewBox="0 0 10 10" refX="5" refY="5" markerWidth="4" markerHeight="4" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="#333"/></marker></defs>${parts.join("")}`;
}

function trackBars(a) {
  chart("chart-tracks").setOption({
    tooltip: { trigger: "axis" },
    legend: { top: 0, data: ["vertical load", "tractive force"] },
    grid: { left: 50, right: 10, top: 50, bottom: 30 },
    xAxis: { type: "category", data: TRACKS.map((t) => t.replace("_", " ")) },
    yAxis: { type: "value", name: "kN" },
    series: [
      { name: "vertical load", type: "bar", data: a.tracks.map((t) => +(t.vertical_load_n / 1000).toFixed(3)) },
      { name: "tractive force", type: "bar", data: a.tracks.map((t) => +((t.tractive_force_n || 0) / 1000).toFixed(3)) },
    ],
  }, true);
}

function pressures(a) {
  const L = vehicle().track.contact_length_m;
  const series = a.tracks.map((t, i) => {
    const c = t.contact_length_m ?? L;
    const start = t.contact === "rear_triangle" ? L - c : 0;
    return { name: TRACKS[i].replace("_", " "), type: "line", symbolSize: 6,
      data: [[+start.toFixed(3), +(t.front_pressure_pa / 1000).toFixed(3)], [+(start + c).toFixed(3), +(t.rear_pressure_pa / 1000).toFixed(3)]] };
  });
  chart("chart-pressure").setOption({
    tooltip: { trigger: "axis" }, legend: { top: 0 }, grid: { left: 50, right: 40, top: 40, bottom: 50 },
    xAxis: { type: "value", name: "m from the front", nameLocation: "middle", nameGap: 28, min: 0, max: L },
    yAxis: { type: "value", name: "kPa" }, series,
  }, true);
}

// ---- Sweep (NDJSON: the plot fills as points arrive) ----
const STEER = ["articulation_deg", "radius_m", "curvature_per_m"];
async function sweep(ev) {
  ev.preventDefault();
  clearErrors("sweep-errors");
  const parameter = $("sweep-parameter").value;
  const req = solveRequest();
  if (parameter === "slope_deg") delete req.terrain.slope_deg;
  if (parameter === "heading_deg") delete req.operating_point.heading_deg;
  if (STEER.includes(parameter)) STEER.forEach((k) => delete req.operating_point[k]);
  if (parameter === "speed_m_per_s") delete req.operating_point.speed_m_per_s;
  const categorical = parameter === "soil_preset";
  req.sweep = categorical ? { parameter, values: Object.keys(state.presets.soil).sort() }
    : { parameter, from: num("sweep-from"), to: num("sweep-to"), step: num("sweep-step") };
  const r = await postJson("/v1/sweep", req, "application/x-ndjson");
  if (!r.ok) { showError("sweep-errors", (await answer(r)).json); return; }
  const pmax = vehicle().steering.max_pressure_pa / 1e6;
  const pts = [];
  state.last.sweep = pts;
  const draw = () => {
    const x = pts.map((p) => p.value);
    const line = (name, f, axis) => ({ name, type: "line", yAxisIndex: axis, showSymbol: false, connectNulls: false,
      data: pts.map((p) => { const y = f(p.result); return [p.value, y === undefined ? null : +y.toFixed(4)]; }) });
    const bands = [];
    let from = null;
    pts.forEach((p, i) => {
      if (!p.result.feasible && from === null) from = i;
      if ((p.result.feasible || i === pts.length - 1) && from !== null) {
        const to = p.result.feasible ? i - 1 : i;
        bands.push([{ xAxis: pts[from].value, itemStyle: { color: "rgba(198,40,40,0.12)" }, name: pts[from].result.status }, { xAxis: pts[to].value }]);
        from = null;
      }
    });
    const series = [
      Object.assign(line("steering moment", (r) => r.vehicle.steering_moment_n_m / 1000, 0), { markArea: { silent: true, data: bands } }),
      line("steering pressure", (r) => (r.vehicle.steering_pressure_pa === undefined ? undefined : r.vehicle.steering_pressure_pa / 1e6), 1),
      { name: "relief pressure", type: "line", yAxisIndex: 1, showSymbol: false, lineStyle: { type: "dashed" },
        data: x.length ? [[x[0], pmax], [x[x.length - 1], pmax]] : [] },
      ...TRACKS.map((t, i) => line(`F_T ${t.replace("_", " ")}`, (r) => (r.tracks[i] ? (r.tracks[i].tractive_force_n || 0) / 1000 : undefined), 0)),
    ];
    chart("chart-sweep").setOption({
      tooltip: { trigger: "axis" }, legend: { type: "scroll", top: 0 }, grid: { left: 60, right: 60, top: 50, bottom: 50 },
      xAxis: categorical ? { type: "category", name: parameter, nameLocation: "middle", nameGap: 28, data: x, axisLabel: { rotate: 30 } }
        : { type: "value", name: parameter, nameLocation: "middle", nameGap: 28, min: "dataMin", max: "dataMax" },
      yAxis: [{ type: "value", name: "kN m · kN" }, { type: "value", name: "MPa" }], series,
    }, true);
    const feasible = pts.filter((p) => p.result.feasible).length;
    $("sweep-status").textContent = `${pts.length} points, ${feasible} feasible`;
  };
  const reader = r.body.getReader();
  const decoder = new TextDecoder();
  let buf = "", pending = false;
  for (;;) {
    const { value, done } = await reader.read();
    if (value) buf += decoder.decode(value, { stream: true });
    let nl;
    while ((nl = buf.indexOf("\n")) >= 0) {
      const line = buf.slice(0, nl).trim();
      buf = buf.slice(nl + 1);
      if (!line) continue;
      const obj = JSON.parse(line);
      if (obj.error) { showError("sweep-errors", obj.error.error ? obj.error : obj); continue; }
      pts.push(obj);
    }
    if (!pending) { pending = true; requestAnimationFrame(() => { pending = false; draw(); }); }
    if (done) break;
  }
  draw();
}

// ---- Envelopes ----
async function envelopes(ev) {
  ev.preventDefault();
  clearErrors("envelope-errors");
  const step = num("envelope-step");
  const base = { vehicle: { preset: $("vehicle-preset").value }, model: model(false),
    headings: { from: 0, to: 360 - step, step }, speed_m_per_s: num("speed"), turn: $("turn").value };
  const slopeReq = Object.assign({ terrain: { soil: { preset: $("soil-preset").value } } }, base);
  slopeReq[$("steer-mode").value] = num("steer-value");
  const radiusReq = Object.assign({ terrain: { slope_deg: num("envelope-slope"), soil: { preset: $("soil-preset").value } },
    quantity: "min_radius" }, base);
  const [s, rr] = await Promise.all([answer(await postJson("/v1/envelope", slopeReq)), answer(await postJson("/v1/envelope", radiusReq))]);
  if (!s.ok) { showError("envelope-errors", s.json); return; }
  if (!rr.ok) { showError("envelope-errors", rr.json); return; }
  state.last.envelope = s.json;
  state.last.radius = rr.json;
  const pts = s.json.points;
  const factors = [...new Set(pts.map((p) => p.limiting_factor))];
  chart("chart-envelope").setOption({
    tooltip: { formatter: (p) => `heading ${p.value[1]}°: max slope ${p.value[0]}° (${p.seriesName} beyond)` },
    legend: { top: 0 },
    polar: { radius: "68%", center: ["50%", "55%"] },
    angleAxis: { type: "value", min: 0, max: 360, startAngle: 90, clockwise: true, interval: 45 },
    radiusAxis: { type: "value", min: 0, name: "°" },
    series: [
      { name: "max slope", type: "line", coordinateSystem: "polar", showSymbol: false, lineStyle: { color: "#999" },
        data: [...pts, pts[0]].filter((p) => p && p.max_slope_deg !== undefined).map((p) => [p.max_slope_deg, p.heading_deg]) },
      ...factors.map((f) => ({ name: f, type: "scatter", coordinateSystem: "polar", itemStyle: { color: COLOURS[f] || "#000" },
        data: pts.filter((p) => p.limiting_factor === f && p.max_slope_deg !== undefined).map((p) => [p.max_slope_deg, p.heading_deg]) })),
    ],
  }, true);
  const rp = rr.json.points;
  chart("chart-radius").setOption({
    tooltip: { trigger: "axis" }, grid: { left: 60, right: 20, bottom: 40 },
    xAxis: { type: "value", name: "heading °", nameLocation: "middle", nameGap: 28, min: 0, max: 360 }, yAxis: { type: "value", name: "m" },
    series: [{ name: "min radius", type: "line", data: rp.filter((p) => p.min_radius_m !== undefined).map((p) => [p.heading_deg, +p.min_radius_m.toFixed(2)]) }],
  }, true);
  const known = pts.filter((p) => p.max_slope_deg !== undefined);
  const worst = known.reduce((m, p) => (m === null || p.max_slope_deg < m.max_slope_deg ? p : m), null);
  $("envelope-status").textContent = `${pts.length} headings` + (worst ? `; least max slope ${worst.max_slope_deg.toFixed(1)}° at heading ${worst.heading_deg}° (${worst.limiting_factor} beyond)` : "");
}

// ---- Terrain ----
async function demBlob() {
  if ($("terrain-example").checked || !$("terrain-file").files.length) return (await fetch("/web/example-dem.tif")).blob();
  return $("terrain-file").files[0];
}
function multipart(request, dem) {
  const fd = new FormData();
  fd.append("request", new Blob([JSON.stringify(request)], { type: "application/json" }));
  fd.append("dem", dem, "dem.tif");
  return fd;
}
function costColour(c, lo, hi) {
  const t = hi > lo ? (c - lo) / (hi - lo) : 0;
  return [Math.round(46 + t * (198 - 46)), Math.round(125 - t * (125 - 40)), Math.round(50 - t * 10)];
}
async function terrainMap(ev) {
  ev.preventDefault();
  clearErrors("terrain-errors");
  const request = { vehicle: { preset: $("vehicle-preset").value }, soil: { preset: $("soil-preset").value },
    model: model(true), directions: { count: num("terrain-directions") }, motion: { curvature_per_m: num("terrain-curvature") },
    outputs: ["summary", "layers", "geometry"] };
  state.demBlob = await demBlob();
  const r = await answer(await call("/v1/terrain/map", { method: "POST", headers: { accept: "application/json" }, body: multipart(request, state.demBlob) }));
  if (!r.ok) { showError("terrain-errors", r.json); return; }
  state.map = r.json;
  state.last.map = r.json;
  state.route = [];
  const layer = $("terrain-layer");
  layer.replaceChildren(...[["any", "any direction"], ["all", "all directions"],
    ...r.json.directions_deg.map((d, k) => [String(k), `travel azimuth ${d}°`])].map(([v, t]) => {
    const o = document.createElement("option"); o.value = v; o.textContent = t; return o; }));
  drawMap();
  const s = r.json.summary;
  $("terrain-status").textContent = `${r.json.grid.rows} × ${r.json.grid.cols} cells, ${r.json.directions_deg.length} directions: ` +
    `${s.passable_any_direction} passable in some direction, ${s.passable_all_directions} in all; ${r.json.stats.lattice_points} lattice points (${r.json.stats.solved} solved, ${r.json.stats.cache_hits} from the cache) in ${r.json.stats.ms.toFixed(0)} ms`;
}
// Per cell: the any (least cost over the feasible directions) or all (worst direction) layer.
function layerCell(i) {
  const m = state.map, choice = $("terrain-layer").value, all = choice === "all";
  const layers = choice === "any" || all ? m.layers : [m.layers[Number(choice)]];
  let best = null, unknown = true, blocked = false;
  for (const l of layers) {
    const st = l.status[i], c = l.cost[i];
    if (st === null) continue;
    unknown = false;
    if (st !== "ok") { blocked = true; continue; }
    best = best === null ? c : all ? Math.max(best, c) : Math.min(best, c);
  }
  if (unknown) return { kind: "unknown" };
  if (all ? blocked || best === null : best === null) return { kind: "lethal" };
  return { kind: "cost", cost: best };
}
function drawMap() {
  const m = state.map, { rows, cols } = m.grid, cv = $("terrain-canvas");
  cv.width = cols; cv.height = rows;
  const ctx = cv.getContext("2d");
  const img = ctx.createImageData(cols, rows);
  const cells = [...Array(rows * cols).keys()].map(layerCell);
  const costs = cells.filter((c) => c.kind === "cost").map((c) => c.cost);
  const lo = Math.min(...costs), hi = Math.max(...costs);
  cells.forEach((c, i) => {
    const rgb = c.kind === "unknown" ? [160, 160, 160] : c.kind === "lethal" ? [0, 0, 0] : costColour(c.cost, lo, hi);
    img.data.set([...rgb, 255], i * 4);
  });
  ctx.putImageData(img, 0, 0);
  if (state.route.length) {
    ctx.strokeStyle = "#1565c0"; ctx.lineWidth = Math.max(1, cols / 150);
    ctx.beginPath();
    state.route.forEach(([x, y], k) => { const [c, r] = toCell(x, y); k ? ctx.lineTo(c, r) : ctx.moveTo(c, r); });
    ctx.stroke();
  }
}
function toCell(x, y) { const g = state.map.grid; return [(x - g.origin[0]) / g.cell_size_m[0], (g.origin[1] - y) / g.cell_size_m[1]]; }
function fromEvent(ev) {
  const cv = $("terrain-canvas"), b = cv.getBoundingClientRect(), g = state.map.grid;
  const c = Math.floor((ev.clientX - b.left) / b.width * g.cols), r = Math.floor((ev.clientY - b.top) / b.height * g.rows);
  return { r, c, i: r * g.cols + c, x: g.origin[0] + (c + 0.5) * g.cell_size_m[0], y: g.origin[1] - (r + 0.5) * g.cell_size_m[1] };
}
function hover(ev) {
  if (!state.map) return;
  const p = fromEvent(ev), m = state.map;
  if (p.r < 0 || p.c < 0 || p.r >= m.grid.rows || p.c >= m.grid.cols) return;
  const cell = layerCell(p.i);
  const status = cell.kind === "cost" ? "ok" : cell.kind === "lethal" ? "impassable" : "unknown";
  const deg = (x) => (x === null || x === undefined ? "–" : x.toFixed(2));
  $("terrain-hover").textContent = `row ${p.r}, col ${p.c}: slope ${deg(m.slope_deg[p.i])}°, aspect ${deg(m.aspect_deg[p.i])}°, ` +
    `${$("terrain-layer").selectedOptions[0].textContent}: ${status}` + (cell.kind === "cost" ? `, cost ${cell.cost.toFixed(4)}` : "");
}
async function checkRoute() {
  clearErrors("terrain-errors");
  if (!state.map || state.route.length < 2) { showError("terrain-errors", { error: "route", message: "click at least two points on the map (or use the example route)" }); return; }
  const request = { vehicle: { preset: $("vehicle-preset").value }, soil: { preset: $("soil-preset").value }, model: model(true),
    route: { type: "LineString", coordinates: state.route }, speed_m_per_s: num("speed") };
  const r = await answer(await call("/v1/terrain/route", { method: "POST", body: multipart(request, state.demBlob) }));
  if (!r.ok) { showError("terrain-errors", r.json); return; }
  state.last.route = r.json;
  const samples = r.json.features.filter((f) => f.geometry.type === "Point").map((f) => f.properties);
  const summary = r.json.features.find((f) => f.geometry.type === "LineString").properties;
  const s = (k) => samples.map((p) => [+p.distance_m.toFixed(2), p[k] === undefined ? null : +p[k].toFixed(4)]);
  const first = summary.first_infeasible_distance_m;
  // Infeasible stretches shaded (feasibility along the route).
  const bands = [];
  let from = null;
  samples.forEach((p, i) => {
    if (!p.feasible && from === null) from = i;
    if ((p.feasible || i === samples.length - 1) && from !== null) {
      const to = p.feasible ? i - 1 : i;
      bands.push([{ xAxis: samples[from].distance_m, itemStyle: { color: "rgba(198,40,40,0.15)" } }, { xAxis: samples[to].distance_m }]);
      from = null;
    }
  });
  const effort = samples.map((p) => [+p.distance_m.toFixed(2), p.traction_effort === undefined ? null : +(100 * p.traction_effort).toFixed(3)]);
  chart("chart-route").setOption({
    tooltip: { trigger: "axis" }, legend: { top: 0 }, grid: { left: 60, right: 60, top: 50, bottom: 50 },
    xAxis: { type: "value", name: "m along the route", nameLocation: "middle", nameGap: 28, min: 0 },
    yAxis: [{ type: "value", name: "m", scale: true }, { type: "value", name: "° · %" }],
    series: [
      { name: "elevation", type: "line", showSymbol: false, data: s("elevation_m"), markArea: { silent: true, data: bands },
        markLine: first === undefined ? undefined : { symbol: "none", lineStyle: { color: "#c62828" }, label: { formatter: "first infeasible" }, data: [{ xAxis: first }] } },
      { name: "slope", type: "line", yAxisIndex: 1, showSymbol: false, data: s("slope_deg") },
      { name: "traction effort (% of weight)", type: "line", yAxisIndex: 1, showSymbol: false, data: effort },
    ],
  }, true);
  $("route-status").textContent = `${samples.length} samples over ${summary.length_m.toFixed(0)} m: ` +
    (summary.feasible ? "feasible all the way" : `first infeasible at ${first.toFixed(0)} m (${summary.worst_limiting_factor})`);
}

// ---- tabs (keyboard: Tab to a tab, Enter/Space or the arrow keys) ----
function select(tab) {
  document.querySelectorAll('[role="tab"]').forEach((t) => {
    const on = t === tab;
    t.setAttribute("aria-selected", on ? "true" : "false");
    t.tabIndex = on ? 0 : -1;
    $(t.getAttribute("aria-controls")).hidden = !on;
  });
  tab.focus();
  Object.values(state.charts).forEach((c) => c.resize());
}
document.addEventListener("DOMContentLoaded", async () => {
  const tabs = [...document.querySelectorAll('[role="tab"]')];
  tabs.forEach((t, i) => {
    t.addEventListener("click", () => select(t));
    t.addEventListener("keydown", (e) => {
      if (e.key === "ArrowRight") select(tabs[(i + 1) % tabs.length]);
      if (e.key === "ArrowLeft") select(tabs[(i + tabs.length - 1) % tabs.length]);
    });
  });
  await loadPresets();
  $("api-key").addEventListener("change", loadPresets);
  $("solve-form").addEventListener("submit", solve);
  $("sweep-form").addEventListener("submit", sweep);
  $("envelope-form").addEventListener("submit", envelopes);
  $("terrain-form").addEventListener("submit", terrainMap);
  $("terrain-canvas").addEventListener("mousemove", hover);
  $("terrain-canvas").addEventListener("click", (ev) => { if (!state.map) return; const p = fromEvent(ev); state.route.push([p.x, p.y]); drawMap(); });
  $("terrain-layer").addEventListener("change", () => state.map && drawMap());
  $("route-check").addEventListener("click", checkRoute);
  $("route-clear").addEventListener("click", () => { state.route = []; state.map && drawMap(); });
  $("route-example").addEventListener("click", async () => {
    const ex = await (await fetch("/web/example-route.json")).json();
    state.route = ex.route.coordinates;
    state.map && drawMap();
  });
  document.body.dataset.ready = "true";
});
