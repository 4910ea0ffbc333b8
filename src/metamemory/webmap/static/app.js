// metamemory live map: memories from /v1/memories drawn on a canvas (coloured by time, pan with a
// drag, zoom with the wheel), a click shows a memory's caption and tiled image, the question box
// asks /v1/ask and draws the answer, its evidence and its route. Polls /v1/status and reloads the
// memories when their count changes (live ingestion). No dependencies, no network beyond this server.
"use strict";

const PAGE = 500;            // memories per /v1/memories request
const POLL_MS = 2000;        // status poll period
const MAX_POINTS = 50000;    // drawn at most (a bigger memory is sampled by the server's paging)
const CLICK_PX = 8;          // a click selects the nearest memory within this many pixels

const canvas = document.getElementById("map");
const ctx = canvas.getContext("2d");
const state = { memories: [], count: -1, view: null, answer: null, selected: null, tmin: 0, tmax: 1 };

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
function draw() {
  if (!state.view) return;
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  for (const m of state.memories) dot(m.x, m.y, 2.5, timeColour(m.time));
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
    if (a.answer) dot(a.answer.x, a.answer.y, 8, "rgb(220, 0, 0)", "#fff");
  }
  if (state.selected) dot(state.selected.x, state.selected.y, 6, "rgba(0,0,0,0)", "#000");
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
  const first = state.view === null || state.count <= 0;
  state.count = count;  // the server's count: a memory bigger than MAX_POINTS is not reloaded every poll
  if (first) fit();
  draw();
}
async function poll() {
  try {
    const s = await api("/v1/status");
    const count = s.count !== undefined ? s.count : s.memories;
    const ingest = s.ingestion && s.ingestion.pending ? " · ingesting " + s.ingestion.pending : "";
    setStatus(count + " memories" + ingest);
    if (count !== state.count) await loadMemories(count);
  } catch (e) {
    setStatus("cannot reach the memory: " + e.message, true);
  }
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
function showAnswer(a) {
  state.answer = a;
  const box = document.getElementById("answer");
  box.hidden = false;
  const text = document.getElementById("answer-text");
  if (a.answer) {
    text.textContent = "(" + a.answer.x.toFixed(1) + ", " + a.answer.y.toFixed(1) + ")";
    text.className = "";
  } else if (a.not_seen) {
    // an answer, not an error: the memory never saw the thing (reasoning names the closest miss)
    text.textContent = "not seen";
    text.className = "";
  } else {
    text.textContent = "no answer: " + (a.reason || "nothing matched");
    text.className = "error";
  }
  document.getElementById("answer-reasoning").textContent = a.reasoning || "";
  const r = a.route;
  document.getElementById("route-text").textContent = r && r.length !== undefined && r.length !== null
    ? "route " + r.length.toFixed(1) + " m from " + (r.start ? r.start.source : "?") : "";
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
  canvas.dataset.answer = a.answer ? a.answer.x + "," + a.answer.y : "";
  canvas.dataset.routePoints = String((r && r.waypoints ? r.waypoints.length : 0));
  draw();
}

document.getElementById("ask-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const question = document.getElementById("question").value.trim();
  if (!question) return;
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

window.addEventListener("resize", resize);
resize();
poll();
setInterval(poll, POLL_MS);

// for tests and scripts: where a world point is drawn now
window.metamemoryMap = { toScreen: toScreen, state: state };
