// tirdtrack annotate: the page. No framework, no build step; the server holds all state, the page
// shows it, sends each edit as soon as it is made and re-reads the state when it changes.
"use strict";

const COLORS = {
  K: "#ffd400", X: "#e53935", t: "#2e9d4a", l: "#ff8c00", p: "#5f6368", a: "#6d1b1b", "-": "#33363c",
};
// timeline: when several frames share one pixel column, the most telling status is drawn
const PRIORITY = "KXlpat-";
const VIEW_NAMES = { tir: "thermal", rgb: "visible", depth: "depth" };
const HANDLE_PX = 7;   // screen pixels around a corner or edge that grab it
const MAX_IMAGES = 800;

const S = {
  dataset: null, session: null, seq: 0, info: null, ann: null, version: -1,
  frame: 0, playing: false, drag: null, pending: [], sending: false, lastFetch: 0,
  fetching: false, progress: null, images: new Map(), canvases: [], scale: 1, offline: false,
  saveError: null,
};

const $ = (id) => document.getElementById(id);

class ApiError extends Error {
  constructor(status, message) { super(message); this.status = status; }
}

async function api(method, path, body) {
  const opt = { method, headers: {} };
  if (body !== undefined) {
    opt.headers["Content-Type"] = "application/json";
    opt.body = JSON.stringify(body);
  }
  let r;
  try {
    r = await fetch(path, opt);
  } catch (err) {
    throw new ApiError(0, "server unreachable");
  }
  let data = null;
  try { data = await r.json(); } catch (err) { data = null; }
  if (!r.ok) throw new ApiError(r.status, (data && data.error) || r.statusText);
  return data;
}

function banner(text) {
  const b = $("banner");
  b.textContent = text || "";
  b.hidden = !text;
}

// -- loading -----------------------------------------------------------------------------------
async function loadDataset() {
  S.dataset = await api("GET", "/api/dataset");
  S.session = S.dataset.session;
  const sel = $("seq-select");
  sel.innerHTML = "";
  for (const s of S.dataset.sequences) {
    const o = document.createElement("option");
    o.value = s.id;
    o.textContent = `${s.name} (${s.n_frames})`;
    sel.appendChild(o);
  }
  const h = parseHash();
  const seq = h.seq !== undefined && h.seq < S.dataset.sequences.length ? h.seq : 0;
  await selectSequence(seq, h.frame || 0);
}

function parseHash() {
  const out = {};
  for (const part of location.hash.replace(/^#/, "").split("&")) {
    const [k, v] = part.split("=");
    if ((k === "seq" || k === "frame") && /^\d+$/.test(v || "")) out[k] = parseInt(v, 10);
  }
  return out;
}

async function selectSequence(id, frame) {
  S.seq = id;
  S.info = S.dataset.sequences[id];
  S.ann = null;
  S.version = -1;
  // nothing is shown until the new state arrives (tests and scripts wait on this)
  document.body.dataset.version = "-1";
  $("seq-select").value = String(id);
  $("tracker-label").textContent = `tracker: ${S.info.tracker}`;
  $("slider").max = String(S.info.n_frames - 1);
  $("frame-input").max = String(S.info.n_frames - 1);
  $("frame-count").textContent = `/ ${S.info.n_frames - 1}`;
  buildViews();
  await fetchAnnotation();
  seek(Math.min(frame, S.info.n_frames - 1));
  document.body.dataset.ready = "1";
}

function buildViews() {
  const box = $("views");
  box.innerHTML = "";
  S.canvases = [];
  for (const view of S.info.views.slice(0, 2)) {
    const fig = document.createElement("figure");
    const c = document.createElement("canvas");
    c.className = "view";
    c.id = `view-${view}`;
    c.dataset.view = view;
    c.dataset.width = S.info.width;
    c.dataset.height = S.info.height;
    const cap = document.createElement("figcaption");
    cap.textContent = VIEW_NAMES[view] || view;
    fig.appendChild(c);
    fig.appendChild(cap);
    box.appendChild(fig);
    attachPointer(c);
    S.canvases.push(c);
  }
  layout();
}

function layout() {
  if (!S.info) return;
  const n = Math.max(1, S.canvases.length);
  const availW = (window.innerWidth - 40 - 10 * (n - 1)) / n;
  const availH = Math.max(200, window.innerHeight - 330);
  S.scale = Math.max(0.5, Math.min(availW / S.info.width, availH / S.info.height));
  const dpr = window.devicePixelRatio || 1;
  for (const c of S.canvases) {
    c.style.width = `${Math.round(S.info.width * S.scale)}px`;
    c.style.height = `${Math.round(S.info.height * S.scale)}px`;
    c.width = Math.round(S.info.width * S.scale * dpr);
    c.height = Math.round(S.info.height * S.scale * dpr);
  }
  const tl = $("timeline");
  tl.width = Math.round(tl.clientWidth * dpr);
  tl.height = Math.round(36 * dpr);
  draw();
}

async function fetchAnnotation() {
  if (S.fetching) return;
  S.fetching = true;
  try {
    const seq = S.seq;
    const ann = await api("GET", `/api/seq/${seq}`);
    // an edit still on its way would be undone on screen by an older state: wait for it
    if (seq === S.seq && S.pending.length === 0) {
      S.ann = ann;
      S.version = ann.version;
      document.body.dataset.version = String(ann.version);
      draw();
    }
    S.lastFetch = performance.now();
  } finally {
    S.fetching = false;
  }
}

// -- images ------------------------------------------------------------------------------------
function image(view, i) {
  const key = `${S.seq}/${view}/${i}`;
  let e = S.images.get(key);
  if (e) return e;
  e = { img: new Image(), loaded: false, failed: false };
  e.img.onload = () => { e.loaded = true; if (i === S.frame) draw(); };
  e.img.onerror = () => { e.failed = true; };
  e.img.src = `/api/seq/${S.seq}/frame/${i}/${view}.png?v=${S.session}`;
  S.images.set(key, e);
  if (S.images.size > MAX_IMAGES) S.images.delete(S.images.keys().next().value);
  return e;
}

function prefetch(from, count) {
  for (let k = 1; k <= count; k++) {
    const i = from + k;
    if (i >= S.info.n_frames) break;
    for (const c of S.canvases) image(c.dataset.view, i);
  }
}

// -- drawing -----------------------------------------------------------------------------------
function currentBox() {
  if (S.drag) return S.drag.box;
  if (!S.ann) return null;
  return S.ann.boxes[S.frame];
}

function statusAt(i) {
  return S.ann ? S.ann.status[i] : "-";
}

function draw() {
  if (!S.info) return;
  const st = statusAt(S.frame);
  const box = currentBox();
  for (const c of S.canvases) {
    const ctx = c.getContext("2d");
    const k = c.width / S.info.width;
    const e = image(c.dataset.view, S.frame);
    ctx.imageSmoothingEnabled = false;
    if (e.loaded) ctx.drawImage(e.img, 0, 0, c.width, c.height);
    else { ctx.fillStyle = "#000"; ctx.fillRect(0, 0, c.width, c.height); }
    if (box) {
      const color = S.drag ? COLORS.K : (COLORS[st] || COLORS.t);
      ctx.strokeStyle = color;
      ctx.lineWidth = Math.max(1.5, 2 * (window.devicePixelRatio || 1));
      ctx.setLineDash(st === "p" && !S.drag ? [6, 4] : st === "l" && !S.drag ? [10, 4] : []);
      ctx.strokeRect(box[0] * k, box[1] * k, box[2] * k, box[3] * k);
      ctx.setLineDash([]);
      ctx.fillStyle = color;
      const hs = 4 * (window.devicePixelRatio || 1);
      for (const [hx, hy] of handles(box)) ctx.fillRect(hx * k - hs, hy * k - hs, 2 * hs, 2 * hs);
    }
    if (st === "X" || st === "a") {
      ctx.fillStyle = "rgba(229,57,53,0.85)";
      ctx.font = `${Math.round(14 * (window.devicePixelRatio || 1))}px system-ui`;
      ctx.fillText(st === "X" ? "ABSENT (keyframe)" : "absent", 8, 20 * (window.devicePixelRatio || 1));
    }
  }
  drawTimeline();
  $("slider").value = String(S.frame);
  if (document.activeElement !== $("frame-input")) $("frame-input").value = String(S.frame);
  const names = { K: "keyframe", X: "absent (keyframe)", a: "absent", t: "tracked",
    l: "tracked, low confidence", p: "pending", "-": "no keyframe yet" };
  let text = `frame ${S.frame} · ${names[st] || st}`;
  if (S.ann && S.ann.scores[S.frame] !== null && st !== "K") text += ` · score ${S.ann.scores[S.frame].toFixed(2)}`;
  if (box) text += ` · box ${box.map((v) => v.toFixed(1)).join(", ")}`;
  if (S.ann) {
    const low = (S.ann.status.match(/l/g) || []).length;
    text += ` · ${S.ann.keyframes.length} keyframes · ${low} low-confidence frames`;
  }
  $("info").textContent = text;
  document.body.dataset.frame = String(S.frame);
}

function handles(b) {
  const [x, y, w, h] = b;
  return [[x, y], [x + w / 2, y], [x + w, y], [x + w, y + h / 2], [x + w, y + h], [x + w / 2, y + h],
    [x, y + h], [x, y + h / 2]];
}

function drawTimeline() {
  const tl = $("timeline");
  const ctx = tl.getContext("2d");
  const W = tl.width, H = tl.height;
  ctx.fillStyle = COLORS["-"];
  ctx.fillRect(0, 0, W, H);
  if (!S.ann || !S.info) return;
  const n = S.info.n_frames;
  const status = S.ann.status;
  const cols = Math.max(1, W);
  for (let x = 0; x < cols; x++) {
    const a = Math.floor((x * n) / cols), b = Math.max(a + 1, Math.floor(((x + 1) * n) / cols));
    let best = "-";
    for (let i = a; i < b && i < n; i++) {
      // keyframes are drawn as ticks below; their column shows what they start
      const s = status[i] === "K" ? "t" : status[i] === "X" ? "a" : status[i];
      if (PRIORITY.indexOf(s) < PRIORITY.indexOf(best)) best = s;
    }
    ctx.fillStyle = COLORS[best] || COLORS["-"];
    ctx.fillRect(x, H * 0.3, 1, H * 0.7);
  }
  const dpr = window.devicePixelRatio || 1;
  for (const kf of S.ann.keyframes) {
    const x = ((kf.frame + 0.5) * W) / n;
    ctx.fillStyle = kf.absent ? COLORS.X : COLORS.K;
    ctx.fillRect(x - dpr, 0, 2 * dpr, H);
  }
  const x = ((S.frame + 0.5) * W) / n;
  ctx.fillStyle = "#fff";
  ctx.fillRect(x - dpr, 0, 2 * dpr, H);
  ctx.beginPath();
  ctx.moveTo(x - 5 * dpr, 0); ctx.lineTo(x + 5 * dpr, 0); ctx.lineTo(x, 7 * dpr); ctx.fill();
}

// -- navigation --------------------------------------------------------------------------------
function seek(i) {
  if (!S.info) return;
  const f = Math.max(0, Math.min(S.info.n_frames - 1, Math.round(i)));
  if (f !== S.frame && S.drag) S.drag = null;
  S.frame = f;
  history.replaceState(null, "", `#seq=${S.seq}&frame=${f}`);
  draw();
  prefetch(f, 4);
}

function keyframeFrames() {
  return S.ann ? S.ann.keyframes.map((k) => k.frame) : [];
}

function nextKeyframe(dir) {
  const ks = keyframeFrames();
  const cand = dir > 0 ? ks.filter((k) => k > S.frame) : ks.filter((k) => k < S.frame).reverse();
  if (cand.length) seek(cand[0]);
}

function nextLow(dir) {
  if (!S.ann) return;
  const st = S.ann.status, n = st.length;
  let i = S.frame;
  // step over the low-confidence run the current frame is in, then find the next one
  while (i >= 0 && i < n && st[i] === "l") i += dir;
  for (let k = 0; k < n; k++) {
    const j = ((i + dir * k) % n + n) % n;
    if (st[j] === "l") {
      let s = j;
      if (dir < 0) while (s > 0 && st[s - 1] === "l") s--;
      seek(s);
      return;
    }
  }
}

let playTimer = null;
function play(on) {
  S.playing = on;
  $("btn-play").textContent = on ? "pause" : "play";
  if (playTimer) { clearTimeout(playTimer); playTimer = null; }
  if (on) tick();
}

function tick() {
  if (!S.playing) return;
  if (S.frame >= S.info.n_frames - 1) { play(false); return; }
  const speed = parseFloat($("speed").value) || 1;
  const interval = 1000 / ((S.info.fps || 25) * speed);
  const next = S.frame + 1;
  prefetch(S.frame, 12);
  const ready = S.canvases.every((c) => image(c.dataset.view, next).loaded);
  if (ready) seek(next);
  playTimer = setTimeout(tick, ready ? interval : 15);
}

// -- editing -----------------------------------------------------------------------------------
function imagePoint(c, e) {
  const r = c.getBoundingClientRect();
  return [((e.clientX - r.left) / r.width) * S.info.width, ((e.clientY - r.top) / r.height) * S.info.height];
}

function hitTest(box, p) {
  if (!box) return "new";
  const tol = HANDLE_PX / S.scale;
  const [x, y, w, h] = box;
  const nearL = Math.abs(p[0] - x) <= tol, nearR = Math.abs(p[0] - (x + w)) <= tol;
  const nearT = Math.abs(p[1] - y) <= tol, nearB = Math.abs(p[1] - (y + h)) <= tol;
  const inX = p[0] >= x - tol && p[0] <= x + w + tol, inY = p[1] >= y - tol && p[1] <= y + h + tol;
  if (!inX || !inY) return "new";
  let m = "";
  if (nearT) m += "n"; else if (nearB) m += "s";
  if (nearL) m += "w"; else if (nearR) m += "e";
  if (m) return m;
  return p[0] > x && p[0] < x + w && p[1] > y && p[1] < y + h ? "move" : "new";
}

const CURSORS = { n: "ns-resize", s: "ns-resize", e: "ew-resize", w: "ew-resize", nw: "nwse-resize",
  se: "nwse-resize", ne: "nesw-resize", sw: "nesw-resize", move: "move", new: "crosshair" };

function dragBox(d, p) {
  const [x, y, w, h] = d.orig || [d.start[0], d.start[1], 0, 0];
  let x0 = x, y0 = y, x1 = x + w, y1 = y + h;
  const dx = p[0] - d.start[0], dy = p[1] - d.start[1];
  if (d.mode === "new") { x0 = d.start[0]; y0 = d.start[1]; x1 = p[0]; y1 = p[1]; }
  else if (d.mode === "move") { x0 += dx; x1 += dx; y0 += dy; y1 += dy; }
  else {
    if (d.mode.includes("w")) x0 += dx;
    if (d.mode.includes("e")) x1 += dx;
    if (d.mode.includes("n")) y0 += dy;
    if (d.mode.includes("s")) y1 += dy;
  }
  const W = S.info.width, H = S.info.height;
  if (d.mode === "move") {
    // keep the size, slide inside the image
    const bw = x1 - x0, bh = y1 - y0;
    x0 = Math.max(0, Math.min(W - bw, x0)); y0 = Math.max(0, Math.min(H - bh, y0));
    x1 = x0 + bw; y1 = y0 + bh;
  }
  let ax = Math.min(x0, x1), bx = Math.max(x0, x1), ay = Math.min(y0, y1), by = Math.max(y0, y1);
  ax = Math.max(0, ax); ay = Math.max(0, ay); bx = Math.min(W, bx); by = Math.min(H, by);
  return [ax, ay, bx - ax, by - ay];
}

function attachPointer(c) {
  c.addEventListener("pointerdown", (e) => {
    if (e.button !== 0 || !S.info) return;
    play(false);
    const p = imagePoint(c, e);
    const box = S.ann ? S.ann.boxes[S.frame] : null;
    // Shift+drag always draws a new box, even over the shown one
    const mode = e.shiftKey ? "new" : hitTest(box, p);
    S.drag = { mode, start: p, orig: mode === "new" ? null : box.slice(), box: box ? box.slice() : null };
    if (mode === "new") S.drag.box = [p[0], p[1], 0, 0];
    c.setPointerCapture(e.pointerId);
    e.preventDefault();
    draw();
  });
  c.addEventListener("pointermove", (e) => {
    if (!S.info) return;
    const p = imagePoint(c, e);
    if (S.drag) {
      S.drag.box = dragBox(S.drag, p);
      draw();
    } else {
      const box = S.ann ? S.ann.boxes[S.frame] : null;
      c.style.cursor = CURSORS[hitTest(box, p)];
    }
  });
  const finish = (e) => {
    if (!S.drag) return;
    const d = S.drag;
    S.drag = null;
    if (c.hasPointerCapture(e.pointerId)) c.releasePointerCapture(e.pointerId);
    const b = d.box;
    const changed = !d.orig || b.some((v, k) => Math.abs(v - d.orig[k]) > 1e-6);
    if (b && b[2] >= 2 && b[3] >= 2 && changed) setKeyframe(S.frame, b);
    else draw();
  };
  c.addEventListener("pointerup", finish);
  c.addEventListener("pointercancel", () => { S.drag = null; draw(); });
}

function round2(v) { return Math.round(v * 100) / 100; }

function setKeyframe(frame, box) {
  const b = box.map(round2);
  applyLocal(frame, b);
  queueEdit(`/api/seq/${S.seq}/keyframe`, { frame, box_xywh: b });
}

function setAbsent(frame) {
  applyLocal(frame, null);
  queueEdit(`/api/seq/${S.seq}/keyframe`, { frame, absent: true });
}

function deleteKeyframe(frame) {
  if (!S.ann || !S.ann.keyframes.some((k) => k.frame === frame)) return;
  S.ann.keyframes = S.ann.keyframes.filter((k) => k.frame !== frame);
  S.ann.status = S.ann.status.slice(0, frame) + "p" + S.ann.status.slice(frame + 1);
  draw();
  queueEdit(`/api/seq/${S.seq}/keyframe/delete`, { frame });
}

// show the edit at once; the server's answer (fetched after it is stored) replaces it
function applyLocal(frame, box) {
  if (!S.ann) return;
  S.ann.keyframes = S.ann.keyframes.filter((k) => k.frame !== frame);
  S.ann.keyframes.push(box ? { frame, box_xywh: box } : { frame, absent: true });
  S.ann.keyframes.sort((a, b) => a.frame - b.frame);
  S.ann.boxes[frame] = box;
  S.ann.status = S.ann.status.slice(0, frame) + (box ? "K" : "X") + S.ann.status.slice(frame + 1);
  draw();
}

function queueEdit(path, body) {
  S.pending.push({ path, body });
  document.body.dataset.pending = String(S.pending.length);
  flush();
}

async function flush() {
  if (S.sending) return;
  S.sending = true;
  try {
    while (S.pending.length) {
      const e = S.pending[0];
      try {
        await api("POST", e.path, e.body);
        S.pending.shift();
        if (S.offline) { S.offline = false; banner(""); }
      } catch (err) {
        if (err.status === 0) {
          S.offline = true;
          banner(`server unreachable: ${S.pending.length} edit(s) not stored yet, retrying`);
          await new Promise((r) => setTimeout(r, 1500));
          continue;
        }
        S.pending.shift();
        banner(`edit refused: ${err.message}`);
      }
      document.body.dataset.pending = String(S.pending.length);
    }
  } finally {
    S.sending = false;
    document.body.dataset.pending = String(S.pending.length);
  }
  await fetchAnnotation();
}

async function save() {
  try {
    await api("POST", "/api/save", { seq: S.seq });
    await pollProgress();
  } catch (err) {
    banner(`save failed: ${err.message}`);
  }
}

// -- progress polling --------------------------------------------------------------------------
async function pollProgress() {
  let p;
  try {
    p = await api("GET", "/api/progress");
  } catch (err) {
    if (!S.offline) banner("server unreachable; the page reconnects when it is back");
    S.offline = true;
    return;
  }
  if (S.offline && S.pending.length === 0) banner("");
  S.offline = false;
  if (p.session !== S.session) {
    // the server restarted (it replayed its journal): read everything again
    S.images.clear();
    await loadDataset();
    return;
  }
  S.progress = p;
  const total = p.done + p.remaining;
  $("progress-fill").style.width = `${Math.round(100 * (p.tracking ? p.fraction : 1))}%`;
  $("progress-text").textContent = p.tracking
    ? `tracking ${p.done}/${total} frames${p.fps ? ` · ${p.fps} fps` : ""}`
    : "all frames tracked";
  document.body.dataset.tracking = p.tracking ? "1" : "0";
  const me = p.sequences[S.seq];
  const ss = $("save-state");
  ss.className = "";
  if (me.save_error) { ss.textContent = me.save_error; ss.className = "error"; }
  else if (me.error) { ss.textContent = me.error; ss.className = "error"; }
  else if (me.unsaved || me.revision > me.saved_revision) { ss.textContent = "unsaved changes (autosave)"; ss.className = "unsaved"; }
  else if (me.saved_at) { ss.textContent = `saved ${new Date(me.saved_at * 1000).toLocaleTimeString()}`; ss.className = "muted"; }
  else { ss.textContent = "nothing to save"; ss.className = "muted"; }
  document.body.dataset.saved = me.unsaved || me.revision > me.saved_revision ? "0" : "1";
  document.body.dataset.savedRevision = String(me.saved_revision);
  // while tracking the boxes fill in once a second: each read merges the whole sequence
  const minGap = p.tracking ? 1000 : 0;
  if (p.version !== S.version && performance.now() - S.lastFetch >= minGap) await fetchAnnotation();
}

async function pollLoop() {
  for (;;) {
    await pollProgress();
    const busy = (S.progress && S.progress.tracking) || S.pending.length > 0 || S.offline;
    await new Promise((r) => setTimeout(r, busy ? 250 : 1000));
  }
}

// -- wiring ------------------------------------------------------------------------------------
function onKey(e) {
  const t = e.target;
  const typing = t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "TEXTAREA");
  if (typing && e.key !== "Escape") return;
  const step = e.shiftKey ? 10 : 1;
  let handled = true;
  switch (e.key) {
    case "ArrowRight": seek(S.frame + step); break;
    case "ArrowLeft": seek(S.frame - step); break;
    case "Home": seek(0); break;
    case "End": seek(S.info.n_frames - 1); break;
    case " ": play(!S.playing); break;
    case "]": nextKeyframe(1); break;
    case "[": nextKeyframe(-1); break;
    case "n": nextLow(1); break;
    case "N": nextLow(-1); break;
    case "k": case "K": case "Enter": {
      const b = S.ann && S.ann.boxes[S.frame];
      if (b && statusAt(S.frame) !== "K") setKeyframe(S.frame, b);
      break;
    }
    case "a": case "A":
      if (statusAt(S.frame) === "X") deleteKeyframe(S.frame); else setAbsent(S.frame);
      break;
    case "Delete": case "Backspace": deleteKeyframe(S.frame); break;
    case "s": case "S":
      if (!e.ctrlKey && !e.metaKey && e.key === "S") { handled = false; break; }
      save();
      break;
    case "Escape": S.drag = null; play(false); $("help").hidden = true; draw(); break;
    case "?": $("help").hidden = !$("help").hidden; break;
    default: handled = false;
  }
  if (handled) e.preventDefault();
}

function timelineSeek(e) {
  const r = $("timeline").getBoundingClientRect();
  seek(((e.clientX - r.left) / r.width) * S.info.n_frames - 0.5);
}

function wire() {
  document.addEventListener("keydown", onKey);
  window.addEventListener("resize", layout);
  $("slider").addEventListener("input", (e) => seek(parseInt(e.target.value, 10)));
  $("frame-input").addEventListener("change", (e) => seek(parseInt(e.target.value, 10) || 0));
  // after Enter the shortcuts work again (they are off while typing in a field)
  $("frame-input").addEventListener("keydown", (e) => { if (e.key === "Enter") e.target.blur(); });
  $("seq-select").addEventListener("change", (e) => selectSequence(parseInt(e.target.value, 10), 0));
  $("btn-first").onclick = () => seek(0);
  $("btn-last").onclick = () => seek(S.info.n_frames - 1);
  $("btn-prev").onclick = () => seek(S.frame - 1);
  $("btn-next").onclick = () => seek(S.frame + 1);
  $("btn-prev-key").onclick = () => nextKeyframe(-1);
  $("btn-next-key").onclick = () => nextKeyframe(1);
  $("btn-play").onclick = () => play(!S.playing);
  $("btn-save").onclick = () => save();
  $("btn-help").onclick = () => { $("help").hidden = !$("help").hidden; };
  $("btn-key").onclick = () => onKey({ key: "k", target: null, preventDefault() {} });
  $("btn-absent").onclick = () => onKey({ key: "a", target: null, preventDefault() {} });
  $("btn-delete").onclick = () => deleteKeyframe(S.frame);
  $("btn-low").onclick = () => nextLow(1);
  const tl = $("timeline");
  let tlDown = false;
  tl.addEventListener("pointerdown", (e) => { tlDown = true; tl.setPointerCapture(e.pointerId); timelineSeek(e); });
  tl.addEventListener("pointermove", (e) => { if (tlDown) timelineSeek(e); });
  tl.addEventListener("pointerup", () => { tlDown = false; });
  window.addEventListener("beforeunload", (e) => {
    // edits are stored on the server as they are made; only ones still in flight can be lost
    if (S.pending.length) { e.preventDefault(); e.returnValue = ""; }
  });
}

window.tirdAnnotate = { state: S, seek, setKeyframe, setAbsent, deleteKeyframe, save };

(async () => {
  wire();
  try {
    await loadDataset();
  } catch (err) {
    banner(`cannot load the dataset: ${err.message}`);
  }
  pollLoop();
})();
