// metamemory live map: memories from /v1/memories drawn on a canvas (coloured by time, pan with a
// drag, zoom with the wheel), a click shows a memory's caption and tiled image, the question box
// asks /v1/ask and draws the answer (every kind: a position, a time, a duration, yes/no, text, or
// "not seen"), its evidence and its route. Axes in metres, a scale bar, a north arrow and the names
// of the places the captions name (signs and named places) make it readable as a map. Polls
// /v1/status (ingestion progress: its `frames` and `ingestion` fields) and reloads the memories
// when their count changes (live ingestion). No dependencies, no network beyond this server.
"use strict";

const PAGE = 500;            // memories per /v1/memories request
const POLL_MS = 2000;        // status poll period
const MAX_POINTS = 50000;    // drawn at most (a bigger memory is sampled by the server's paging)
const CLICK_PX = 8;          // a click selects the nearest memory within this many pixels
const MAX_PLACES = 40;       // place names drawn at most (the most mentioned first)

const canvas = document.getElementById("map");
const ctx = canvas.getContext("2d");
const state = { memories: [], count: -1, view: null, answer: null, selected: null, tmin: 0, tmax: 1, places: [] };

function token() { return document.getElementById("token").value.trim(); }
function headers(extra) {
  const h = Object.assign({}, extra || {});
  if (token()) h["Authorization"] = "Bearer " + token();
  return h;
}
async function api(path, options) {
  const opts = Object.assign({}, options || {});
  opts.headers = headers(opts.headers);
  const reply = await fetch(path, opts);
  let body = null;
  try { body = await reply.json(); } catch (e) { body = null; }
  if (!reply.ok) {
    const why = body && (body.detail || body.error) ? (body.error + ": " + (body.detail || "")) : reply.statusText;
    throw new Error(why);
  }
  return body;
}
function setStatus(text, error) {
  const el = document.getElementById("status");
  el.textContent = text;
  el.className = error ? "error" : "";
}

// ---- view: world <-> screen -------------------------------------------------------------------

function resize() {
  const r = canvas.getBoundingClientRect();
  canvas.width = Math.max(1, Math.round(r.width));
  canvas.height = Math.max(1, Math.round(r.height));
  if (state.view === null) fit();
  draw();
}
function fit() {
  const pts = state.memories;
  if (!pts.length) { state.view = { cx: 0, cy: 0, scale: 4 }; return; }
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const m of pts) { x0 = Math.min(x0, m.x); x1 = Math.max(x1, m.x); y0 = Math.min(y0, m.y); y1 = Math.max(y1, m.y); }
  const w = Math.max(x1 - x0, 1), h = Math.max(y1 - y0, 1);
  const scale = 0.9 * Math.min(canvas.width / w, canvas.height / h);
  state.view = { cx: (x0 + x1) / 2, cy: (y0 + y1) / 2, scale: scale };
}
function toScreen(x, y) {
  const v = state.view;
  return [canvas.width / 2 + (x - v.cx) * v.scale, canvas.height / 2 - (y - v.cy) * v.scale];
}
function toWorld(px, py) {
  const v = state.view;
  return [v.cx + (px - canvas.width / 2) / v.scale, v.cy - (py - canvas.height / 2) / v.scale];
}

// viridis-like ramp from dark purple (early) to yellow (late)
const RAMP = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
function timeColour(t) {
  const f = state.tmax > state.tmin ? (t - state.tmin) / (state.tmax - state.tmin) : 0;
  const s = Math.min(Math.max(f, 0), 1) * (RAMP.length - 1);
  const i = Math.min(Math.floor(s), RAMP.length - 2), u = s - i;
  const c = RAMP[i].map((a, k) => Math.round(a + u * (RAMP[i + 1][k] - a)));
  return "rgb(" + c.join(",") + ")";
}

// ---- drawing ----------------------------------------------------------------------------------

function dot(x, y, r, fill, stroke) {
  const [px, py] = toScreen(x, y);
  ctx.beginPath(); ctx.arc(px, py, r, 0, 2 * Math.PI);
  ctx.fillStyle = fill; ctx.fill();
  if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = 1.5; ctx.stroke(); }
}
function niceStep(minMetres) {
  const p = Math.pow(10, Math.floor(Math.log10(minMetres)));
  for (const m of [1, 2, 5, 10]) if (m * p >= minMetres) return m * p;
  return 10 * p;
}
function fmtMetres(v) { return (Math.abs(v) < 1e-9 ? 0 : +v.toFixed(6)) + ""; }
function drawAxes() {
  const v = state.view, w = canvas.width, h = canvas.height;
  const step = niceStep(70 / v.scale);
  const [x0, y1] = toWorld(0, 0), [x1, y0] = toWorld(w, h);
  ctx.save();
  ctx.font = "11px system-ui, sans-serif"; ctx.fillStyle = "#5a6473"; ctx.strokeStyle = "rgba(90, 100, 115, 0.15)";
  ctx.lineWidth = 1;
  ctx.textAlign = "center"; ctx.textBaseline = "bottom";
  for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) {
    const [px] = toScreen(x, 0);
    ctx.beginPath(); ctx.moveTo(px, 0); ctx.lineTo(px, h); ctx.stroke();
    ctx.fillText(fmtMetres(x), px, h - 2);
  }
  ctx.textAlign = "left"; ctx.textBaseline = "middle";
  for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) {
    const [, py] = toScreen(0, y);
    ctx.beginPath(); ctx.moveTo(0, py); ctx.lineTo(w, py); ctx.stroke();
    ctx.fillText(fmtMetres(y), 3, py);
  }
  ctx.textAlign = "left"; ctx.textBaseline = "top";
  ctx.fillText("x, y in metres", 28, 4);
  // scale bar, bottom right
  const bar = step * v.scale, bx = w - 12 - bar, by = h - 34;
  ctx.strokeStyle = "#1d2430"; ctx.lineWidth = 3;
  ctx.beginPath(); ctx.moveTo(bx, by); ctx.lineTo(bx + bar, by); ctx.stroke();
  ctx.lineWidth = 1.5;
  ctx.beginPath(); ctx.moveTo(bx, by - 5); ctx.lineTo(bx, by + 5); ctx.moveTo(bx + bar, by - 5); ctx.lineTo(bx + bar, by + 5); ctx.stroke();
  ctx.fillStyle = "#1d2430"; ctx.textAlign = "center"; ctx.fillText(fmtMetres(step) + " m", bx + bar / 2, by - 4);
  // north arrow (+y), top right
  const nx = w - 22, ny = 14;
  ctx.beginPath(); ctx.moveTo(nx, ny); ctx.lineTo(nx - 7, ny + 20); ctx.lineTo(nx, ny + 15); ctx.lineTo(nx + 7, ny + 20); ctx.closePath();
  ctx.fill();
  ctx.textBaseline = "top"; ctx.fillText("N", nx, ny + 22);
  ctx.restore();
}
function drawPlaces() {
  ctx.save();
  ctx.font = "600 12px system-ui, sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
  ctx.lineWidth = 3; ctx.strokeStyle = "rgba(255, 255, 255, 0.9)"; ctx.fillStyle = "#2b3440";
  for (const p of state.places) {
    const [px, py] = toScreen(p.x, p.y);
    if (px < -50 || py < -20 || px > canvas.width + 50 || py > canvas.height + 20) continue;
    ctx.strokeText(p.name, px, py - 10); ctx.fillText(p.name, px, py - 10);
  }
  ctx.restore();
}
function draw() {
  if (!state.view) return;
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  drawAxes();
  for (const m of state.memories) dot(m.x, m.y, 2.5, timeColour(m.time));
  drawPlaces();
  const a = state.answer;
  if (a) {
    const route = (a.route && a.route.waypoints) || [];
    if (route.length > 1) {
      ctx.beginPath();
      route.forEach((p, i) => { const [px, py] = toScreen(p[0], p[1]); if (i) ctx.lineTo(px, py); else ctx.moveTo(px, py); });
      ctx.strokeStyle = "rgb(30, 100, 230)"; ctx.lineWidth = 3; ctx.stroke();
      const [sx, sy] = toScreen(route[0][0], route[0][1]);
      ctx.fillStyle = "rgb(30, 100, 230)"; ctx.fillRect(sx - 5, sy - 5, 10, 10);
    }
    for (const e of a.evidence || []) dot(e.x, e.y, 5, "rgb(255, 150, 0)", "#fff");
    const at = answerPoint(a);
    if (at) dot(at.x, at.y, 8, "rgb(220, 0, 0)", "#fff");
  }
  if (state.selected) dot(state.selected.x, state.selected.y, 6, "rgba(0,0,0,0)", "#000");
}

// the names of the places the memory knows: what signs read and the named places its captions
// speak of ("the Library reading room"), each drawn at the median of the memories that name it
const SIGN = /sign(?: reads| saying|:)\s*['"\u2018\u201c]([^'"\u2019\u201d]{2,40})['"\u2019\u201d]/g;
const NAMED = /\bthe ([A-Z][\w'&-]*(?: (?:[A-Z][\w'&-]*|[0-9]+))*)/g;
function median(values) { const v = values.slice().sort((a, b) => a - b); return v[Math.floor(v.length / 2)]; }
function placeNames(memories) {
  const seen = new Map();
  for (const m of memories) {
    const names = new Set();
    for (const re of [SIGN, NAMED]) { re.lastIndex = 0; let g; while ((g = re.exec(m.caption || ""))) names.add(g[1].trim()); }
    for (const n of names) { if (!seen.has(n)) seen.set(n, []); seen.get(n).push(m); }
  }
  return [...seen.entries()].sort((a, b) => b[1].length - a[1].length).slice(0, MAX_PLACES)
    .map(([name, ms]) => ({ name: name, x: median(ms.map((m) => m.x)), y: median(ms.map((m) => m.y)), n: ms.length }));
}

// ---- data -------------------------------------------------------------------------------------

async function loadMemories(count) {
  const items = [];
  let total = Infinity;
  for (let offset = 0; offset < total && items.length < MAX_POINTS; offset += PAGE) {
    const page = await api("/v1/memories?limit=" + PAGE + "&offset=" + offset);
    total = page.total;
    if (!page.items.length) break;
    items.push(...page.items);
  }
  state.memories = items;
  state.tmin = Math.min(...items.map((m) => m.time));
  state.tmax = Math.max(...items.map((m) => m.time));
  state.places = placeNames(items);
  canvas.dataset.places = String(state.places.length);
  const first = state.view === null || state.count <= 0;
  state.count = count;  // the server's count: a memory bigger than MAX_POINTS is not reloaded every poll
  if (first) fit();
  draw();
}
async function poll() {
  try {
    const s = await api("/v1/status");
    const count = s.count !== undefined ? s.count : s.memories;
    setStatus(count + " memories" + ingesting(s));
    if (count !== state.count) await loadMemories(count);
  } catch (e) {
    setStatus("cannot reach the memory: " + e.message, true);
  }
}

// what /v1/status says is being ingested: spooled frames waiting for their captions, a batch being
// captioned, posted segments being written
function ingesting(s) {
  const f = s.frames || {}, parts = [];
  if (f.frames_pending) parts.push(f.frames_pending + " frames in " + f.batches_pending + " batch" + (f.batches_pending === 1 ? "" : "es"));
  else if (f.processing) parts.push("captioning a batch");
  if (s.ingestion && s.ingestion.writing) parts.push("storing posted segments");
  return parts.length ? " · ingesting " + parts.join(", ") : "";
}

// ---- interaction ------------------------------------------------------------------------------

async function showMemory(m) {
  state.selected = m; draw();
  document.getElementById("memory").hidden = false;
  document.getElementById("memory-id").textContent = m.id;
  document.getElementById("memory-caption").textContent = m.caption;
  const img = document.getElementById("memory-image");
  img.removeAttribute("src");
  try {
    const reply = await fetch("/v1/memories/" + encodeURIComponent(m.id) + "/image", { headers: headers() });
    if (reply.ok) img.src = URL.createObjectURL(await reply.blob());
  } catch (e) { /* a memory without an image (captions-only) shows its caption alone */ }
}
// the point an answer is drawn at: a position answer's place (other kinds are drawn by their evidence)
function answerPoint(a) {
  const v = a.answer;
  return v && typeof v.x === "number" && typeof v.y === "number" ? v : null;
}
function fmtMinutes(m) { return m < 1 ? Math.round(m * 60) + " s" : m < 120 ? m.toFixed(1) + " min" : (m / 60).toFixed(1) + " h"; }
function localTime(iso) { const d = new Date(iso); return isNaN(d) ? String(iso) : d.toISOString().replace("T", " ").slice(0, 19) + " UTC"; }
// one line for an answer of any kind; [text, css class]
function answerLine(a) {
  const v = a.answer, kind = a.kind || "position";
  if (a.not_seen || (!v && (a.reason || "").startsWith("not seen"))) return ["not seen", "notseen"];
  if (!v) return ["no answer: " + (a.reason || "nothing matched"), "error"];
  if (kind === "time" && v.time) return ["seen at " + localTime(v.time) + (typeof v.minutes_ago === "number" ? " (" + fmtMinutes(v.minutes_ago) + " before " + localTime(v.now) + ")" : ""), ""];
  if (kind === "duration" && typeof v.minutes === "number") return [fmtMinutes(v.minutes) + (v.from ? " (" + localTime(v.from) + " to " + localTime(v.to) + ")" : ""), ""];
  if (kind === "binary" && typeof v.value === "boolean") return [v.value ? "yes" : "no", ""];
  if (kind === "text" && typeof v.text === "string") return [v.text, ""];
  const p = answerPoint(a);
  if (p) return ["(" + p.x.toFixed(1) + ", " + p.y.toFixed(1) + ")", ""];
  return ["answer: " + JSON.stringify(v), ""];
}
function showAnswer(a) {
  state.answer = a;
  const box = document.getElementById("answer");
  box.hidden = false;
  const text = document.getElementById("answer-text");
  const [line, cls] = answerLine(a);
  text.textContent = line;
  text.className = cls;
  document.getElementById("answer-reasoning").textContent = a.reasoning || "";
  const r = a.route;
  document.getElementById("route-text").textContent = r && typeof r.length === "number"
    ? "route " + r.length.toFixed(1) + " m from " + (r.start ? r.start.source : "?") : (r && r.reason) || "";
  const list = document.getElementById("evidence");
  list.replaceChildren(...(a.evidence || []).map((e) => {
    const li = document.createElement("li");
    li.textContent = e.caption;
    li.title = e.id;
    return li;
  }));
  const map = document.getElementById("cognitive-map");
  if (typeof a.cognitive_map === "string" && a.cognitive_map.startsWith("data:image/png;base64,")) {
    map.src = a.cognitive_map;
    map.hidden = false;
  } else {
    map.removeAttribute("src");
    map.hidden = true;
  }
  const at = answerPoint(a);
  canvas.dataset.answer = at ? at.x + "," + at.y : "";
  canvas.dataset.kind = a.not_seen ? "not_seen" : (a.kind || "position");
  canvas.dataset.routePoints = String((r && r.waypoints ? r.waypoints.length : 0));
  draw();
}

document.getElementById("ask-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const question = document.getElementById("question").value.trim();
  if (!question) {  // nothing to ask: say so, and leave no earlier answer or error standing
    showAnswer({ answer: null, kind: "position", reason: "type a question first, e.g. 'Where is the nearest fire extinguisher?'", evidence: [], route: null });
    return;
  }
  const button = document.getElementById("ask");
  button.disabled = true;
  try {
    showAnswer(await api("/v1/ask", {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify({ question: question, map: true }),
    }));
  } catch (e) {
    showAnswer({ answer: null, reason: e.message, evidence: [], route: null });
  } finally {
    button.disabled = false;
  }
});

let drag = null;
canvas.addEventListener("mousedown", (e) => { drag = { x: e.offsetX, y: e.offsetY, moved: false }; });
window.addEventListener("mouseup", (e) => {
  if (drag && !drag.moved && e.target === canvas) {
    let best = null, bestD = CLICK_PX;
    for (const m of state.memories) {
      const [px, py] = toScreen(m.x, m.y);
      const d = Math.hypot(px - e.offsetX, py - e.offsetY);
      if (d <= bestD) { best = m; bestD = d; }
    }
    if (best) showMemory(best);
  }
  drag = null;
});
canvas.addEventListener("mousemove", (e) => {
  if (!drag) return;
  const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
  if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
  state.view.cx -= dx / state.view.scale; state.view.cy += dy / state.view.scale;
  drag.x = e.offsetX; drag.y = e.offsetY;
  draw();
});
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  const [wx, wy] = toWorld(e.offsetX, e.offsetY);
  const f = Math.exp(-e.deltaY * 0.0015);
  state.view.scale *= f;
  // keep the point under the cursor where it is
  state.view.cx = wx - (e.offsetX - canvas.width / 2) / state.view.scale;
  state.view.cy = wy + (e.offsetY - canvas.height / 2) / state.view.scale;
  draw();
}, { passive: false });
document.getElementById("token").addEventListener("change", poll);
// the cognitive map, large on click (a click anywhere or Escape closes it)
const overlay = document.getElementById("overlay");
document.getElementById("cognitive-map").addEventListener("click", () => {
  document.getElementById("overlay-image").src = document.getElementById("cognitive-map").src;
  overlay.hidden = false;
});
overlay.addEventListener("click", () => { overlay.hidden = true; });
window.addEventListener("keydown", (e) => { if (e.key === "Escape") overlay.hidden = true; });

window.addEventListener("resize", resize);
resize();
poll();
setInterval(poll, POLL_MS);

// for tests and scripts: where a world point is drawn now
window.metamemoryMap = { toScreen: toScreen, state: state };
