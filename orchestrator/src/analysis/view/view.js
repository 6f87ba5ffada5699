"use strict";
// The swarm's replay page (and, with D.live, the live page of `orchestrator watch`).
// Data: the JSON of the script element `run-data` (see orchestrator/src/analysis/view.rs).
// Hash options: #step=N&layer=none|target|obstacle|path|sum|nav&net=0|1&trail=N&speed=N&play=1&bench=1
(function () {
  const D = JSON.parse(document.getElementById("run-data").textContent);
  // how the run was executed (the one part that differs between equivalent runs): its faults
  // [step, event, agent, recovery_ms] and its tiles [tx, ty, x0, y0, w, h, host]
  const EXEC = JSON.parse(document.getElementById("fault-events").textContent);
  const FAULTS = Array.isArray(EXEC) ? EXEC : EXEC.faults || [];
  let NET = (!Array.isArray(EXEC) && EXEC.network) || { tiles: [], hosts: 1, processes: false };
  const FR = JSON.parse(document.getElementById("field-frames").textContent);
  const K = D.stride || 1; // the page holds every K-th step
  const I = (s) => Math.floor(s / K);
  const W = D.width, H = D.height, N = D.uavs;
  // Pixels per cell: cell (x, y) is the square [x*S, (x+1)*S) x [(H-1-y)*S, (H-y)*S) (y grows north).
  const S = Math.max(2, Math.min(16, Math.floor(640 / Math.max(W, H))));
  const HEAD = [[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]];
  const MODE_COLOUR = {
    start: "#000000", info: "#1f77b4", random: "#ff7f0e", target: "#d62728", escape: "#9467bd",
    sweep: "#2ca02c", stay: "#7f7f7f", leader: "#e377c2", follower: "#17becf", transit: "#8c564b",
  };
  const $ = (id) => document.getElementById(id);
  const hash = new URLSearchParams(location.hash.slice(1));

  function b64(s) {
    const bin = atob(s || "");
    const u = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) u[i] = bin.charCodeAt(i);
    return u;
  }
  const f32 = (s) => { const u = b64(s); return new Float32Array(u.buffer, 0, u.length >> 2); };

  // ---- the store: per (step, uav) position, heading, mode; per step found and coverage ----
  const modes = D.modes.slice();
  const modeIndex = (name) => { let i = modes.indexOf(name); if (i < 0) { modes.push(name); i = modes.length - 1; } return i; };
  let last = D.last;
  let cap = Math.max(I(last) + 1, 16);
  let pos = new Float32Array(2 * N * cap).fill(NaN);
  let head = new Uint8Array(N * cap).fill(255);
  let mode = new Uint8Array(N * cap).fill(255);
  let found = new Uint16Array(cap);
  let cov = new Float32Array(cap).fill(NaN);
  if (D.pos) {
    const u = b64(D.pos);
    if (D.pos_type === "i16") {
      const a = new Int16Array(u.buffer, 0, u.length >> 1);
      for (let i = 0; i < a.length; i++) pos[i] = a[i] === -32768 ? NaN : a[i];
    } else pos.set(new Float32Array(u.buffer, 0, u.length >> 2));
    head.set(b64(D.head));
    mode.set(b64(D.mode));
    const fu = b64(D.found);
    found.set(new Uint16Array(fu.buffer, 0, fu.length >> 1));
    cov.set(f32(D.coverage));
  } else {
    D.starts.forEach((p, k) => { pos[2 * k] = p[0]; pos[2 * k + 1] = p[1]; head[k] = 2; mode[k] = modeIndex("start"); });
    cov[0] = 0;
  }
  function grow(step) {
    if (step < cap) return;
    let c = cap; while (c <= step) c *= 2;
    const np = new Float32Array(2 * N * c).fill(NaN); np.set(pos); pos = np;
    const nh = new Uint8Array(N * c).fill(255); nh.set(head); head = nh;
    const nm = new Uint8Array(N * c).fill(255); nm.set(mode); mode = nm;
    const nf = new Uint16Array(c); nf.set(found); found = nf;
    const nc = new Float32Array(c).fill(NaN); nc.set(cov); cov = nc;
    cap = c;
  }

  // ---- events: [step, kind, a, b, c]; kind 0 found, 1 revisited, 2 signal, 3 obstacle, 4 leader, 5 fault ----
  const events = D.events.slice();
  for (const f of FAULTS) events.push([f[0], 5, f[1], f[2], f[3] == null ? 0 : f[3]]);
  events.sort((a, b) => a[0] - b[0]);
  const targetIds = D.targets.map((t) => t[0]);
  const bg = document.createElement("canvas"); bg.width = W * S; bg.height = H * S;
  let bgKey = null; // what bg shows
  let targetState = null; // per target: {found, signals: [[on, off]]}
  let obstacleMarked = null; // cell index -> step marked
  let markedSteps = []; // the steps of first marks, ascending
  let faultsByAgent = new Map(); // agent name -> its fault events, in step order
  function deriveEvents() {
    faultsByAgent = new Map();
    for (const e of events) if (e[1] === 5) { if (!faultsByAgent.has(e[3])) faultsByAgent.set(e[3], []); faultsByAgent.get(e[3]).push(e); }
    targetState = new Map(targetIds.map((id) => [id, { found: Infinity, signals: [] }]));
    obstacleMarked = new Map();
    for (const e of events) {
      const t = targetState.get(e[2]);
      if (e[1] === 0 && t) t.found = Math.min(t.found, e[0]);
      else if (e[1] === 2 && t) t.signals.push([e[0], Infinity]);
      else if (e[1] === 1 && t) { const s = t.signals[t.signals.length - 1]; if (s && s[1] === Infinity) s[1] = e[0]; }
      else if (e[1] === 3) { const i = e[3] * W + e[2]; if (!obstacleMarked.has(i)) obstacleMarked.set(i, e[0]); }
    }
    markedSteps = Array.from(obstacleMarked.values()).sort((a, b) => a - b);
    bgKey = null;
  }
  deriveEvents();
  function describe(e) {
    switch (e[1]) {
      case 0: return `target ${e[2]} found by uav ${e[3]}`;
      case 1: return `target ${e[2]} revisited by uav ${e[3]} (response ${e[4]} steps)`;
      case 2: return `target ${e[2]}: revisit signal on`;
      case 3: return `obstacle (${e[2]}, ${e[3]}) marked by uav ${e[4]}`;
      case 4: return `leader ${e[2]} arrived at the target region`;
      default: return `${e[3]}: ${String(e[2]).replace("agent_", "")}` + (e[2] === "agent_restarted" && e[4] ? ` (recovered in ${Math.round(e[4])} ms)` : "");
    }
  }

  // ---- fields: per dumped step, layers as Float32Arrays (row-major, y outer) ----
  const LAYERS = [["none", "none"], ["target", "target pheromone"], ["obstacle", "obstacle pheromone"], ["path", "path pheromone"], ["sum", "Eq. 9 sum"]];
  // Two kinds: exact (a --dump-fields step, or a live frame) with its layers decoded, and
  // the display copy of field-frames.bin (one byte a cell per layer), decoded when drawn.
  const fields = []; // sorted by step (an exact one before a frame of its step): {step, exact, layers | frame}
  function insertField(g) {
    let i = 0;
    while (i < fields.length && (fields[i].step < g.step || (fields[i].step === g.step && fields[i].exact && !g.exact))) i++;
    if (i < fields.length && fields[i].step === g.step && fields[i].exact === g.exact) fields[i] = g;
    else fields.splice(i, 0, g);
  }
  function addNavLayer() { if (!LAYERS.some((l) => l[0] === "nav")) { LAYERS.push(["nav", "guiding field (log)"]); fillLayerMenu(); } }
  function addField(f) {
    const layers = {};
    for (const k of ["target", "obstacle", "path", "sum", "nav"]) if (f[k]) layers[k] = f32(f[k]);
    insertField({ step: f.step, exact: true, layers });
    if (layers.nav) addNavLayer();
    const dl = $("dumps"); dl.textContent = "";
    for (const g of fields) if (g.exact) { const o = document.createElement("option"); o.value = g.step; dl.appendChild(o); }
  }
  const frameBytes = b64(FR.data), frameCells = FR.width * FR.height;
  const frameLen = 4 + FR.layers.length * (8 + frameCells);
  function decodeFrame(k) {
    const dv = new DataView(frameBytes.buffer), layers = {};
    FR.layers.forEach((name, l) => {
      const at = k * frameLen + 4 + l * (8 + frameCells);
      const lo = dv.getFloat32(at, true), hi = dv.getFloat32(at + 4, true), span = hi - lo;
      const v = new Float32Array(frameCells);
      for (let i = 0; i < frameCells; i++) {
        const c = frameBytes[at + 8 + i];
        v[i] = name === "nav" ? (c === 0 ? 0 : Math.pow(10, lo + ((c - 1) / 254) * span)) : lo + (c / 255) * span;
      }
      layers[name] = v;
    });
    const [a, b, c] = D.lambdas, sum = new Float32Array(frameCells);
    for (let i = 0; i < frameCells; i++) sum[i] = a * layers.target[i] + b * layers.obstacle[i] + c * layers.path[i];
    layers.sum = sum;
    return layers;
  }
  let decoded = []; // the frames decoded last (a few: playing walks through them)
  function layersOf(f) {
    if (f.layers) return f.layers;
    const hit = decoded.find((d) => d.f === f);
    if (hit) return hit.layers;
    const layers = decodeFrame(f.frame);
    decoded.unshift({ f, layers }); decoded = decoded.slice(0, 4);
    return layers;
  }
  FR.steps.forEach((step, k) => insertField({ step, exact: false, frame: k }));
  function fieldAt(t) { // the latest field at or before t (the exact one of a step first), else none
    let best = null;
    for (const f of fields) { if (f.step > t) break; if (!best || best.step < f.step) best = f; }
    return best;
  }

  // ---- colours ----
  const VIRIDIS = [[68, 1, 84], [72, 40, 120], [62, 73, 137], [49, 104, 142], [38, 130, 142], [31, 158, 137], [53, 183, 121], [109, 205, 89], [180, 222, 44], [253, 231, 37]];
  function viridis(u) {
    u = Math.min(1, Math.max(0, u)) * (VIRIDIS.length - 1);
    const i = Math.min(VIRIDIS.length - 2, Math.floor(u)), f = u - i, a = VIRIDIS[i], b = VIRIDIS[i + 1];
    return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])];
  }
  const colourOf = (m) => MODE_COLOUR[modes[m]] || "#444444";

  // ---- the map ----
  const map = $("map");
  map.width = W * S; map.height = H * S;
  const ctx = map.getContext("2d");
  const px = (x) => (x + 0.5) * S, py = (y) => (H - 1 - y + 0.5) * S;
  const obstacles = [];
  for (let i = 0; i < D.obstacles.length; i += 2) obstacles.push([D.obstacles[i], D.obstacles[i + 1]]);
  const heatCache = new Map(); // "x|q step/layer" -> {canvas, lo, hi, log}
  function heat(f, name) {
    const key = (f.exact ? "x" : "q") + f.step + "/" + name;
    if (heatCache.has(key)) return heatCache.get(key);
    if (heatCache.size > 64) heatCache.clear();
    const v = layersOf(f)[name];
    const log = name === "nav";
    const val = (x) => (log ? Math.log10(Math.max(x, 1e-300)) : x);
    let lo = Infinity, hi = -Infinity;
    for (let i = 0; i < v.length; i++) { if (log && !(v[i] > 0)) continue; const x = val(v[i]); if (x < lo) lo = x; if (x > hi) hi = x; }
    if (!(hi > lo)) { hi = lo + 1; if (!isFinite(lo)) { lo = 0; hi = 1; } }
    const c = document.createElement("canvas"); c.width = W; c.height = H;
    const g = c.getContext("2d"), img = g.createImageData(W, H);
    for (let y = 0; y < H; y++) for (let x = 0; x < W; x++) {
      const raw = v[y * W + x];
      const rgb = log && !(raw > 0) ? [40, 40, 40] : viridis((val(raw) - lo) / (hi - lo));
      const o = 4 * ((H - 1 - y) * W + x);
      img.data[o] = rgb[0]; img.data[o + 1] = rgb[1]; img.data[o + 2] = rgb[2]; img.data[o + 3] = 255;
    }
    g.putImageData(img, 0, 0);
    const r = { canvas: c, lo, hi, log };
    heatCache.set(key, r);
    return r;
  }

  let t = 0, layer = "none", trail = 20;
  function drawMap() {
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.imageSmoothingEnabled = false;
    const f = layer !== "none" ? fieldAt(t) : null;
    const h = f && layersOf(f)[layer] ? heat(f, layer) : null;
    $("field-label").textContent = layer === "none" ? "" : h ? `fields of step ${f.step}` + (f.exact ? (D.live ? " (live)" : " (exact dump)") : " (display copy)") : fields.length ? "no fields yet at this step" : "no fields recorded";
    drawLegend(h);
    // the background (layer, obstacles: marked by step t dark, not yet marked light), cached
    let marked = 0;
    { let lo = 0, hi = markedSteps.length; while (lo < hi) { const m = (lo + hi) >> 1; if (markedSteps[m] <= t) lo = m + 1; else hi = m; } marked = lo; }
    const key = (h ? (f.exact ? "x" : "q") + f.step + "/" + layer : "none") + "/" + marked;
    if (bgKey !== key) {
      const g = bg.getContext("2d");
      g.imageSmoothingEnabled = false;
      g.fillStyle = "#ffffff"; g.fillRect(0, 0, bg.width, bg.height);
      if (h) g.drawImage(h.canvas, 0, 0, W * S, H * S);
      for (const [x, y] of obstacles) {
        const m = obstacleMarked.get(y * W + x);
        g.fillStyle = m !== undefined && m <= t ? (h ? "rgba(60,60,60,0.75)" : "#5a5a5a") : (h ? "rgba(170,170,170,0.6)" : "#c8c8c8");
        g.fillRect(x * S, (H - 1 - y) * S, S, S);
      }
      bgKey = key;
    }
    ctx.drawImage(bg, 0, 0);
    if (D.region) {
      const r = D.region;
      ctx.strokeStyle = "#e377c2"; ctx.lineWidth = 2; ctx.setLineDash([6, 4]);
      ctx.strokeRect(r.x * S, (H - r.y - r.h) * S, r.w * S, r.h * S);
      ctx.setLineDash([]);
      ctx.beginPath(); ctx.arc(px(r.cx), py(r.cy), Math.max(3, S * 0.6), 0, 2 * Math.PI); ctx.stroke();
    }
    // trails over the last `trail` steps
    ctx.lineWidth = Math.max(1, S / 5);
    for (let k = 0; k < N; k++) {
      ctx.beginPath();
      let pen = false;
      for (let j = I(Math.max(0, t - trail)); j <= I(t); j++) {
        const i = 2 * (j * N + k), x = pos[i], y = pos[i + 1];
        if (Number.isNaN(x)) { pen = false; continue; }
        if (pen) ctx.lineTo(px(x), py(y)); else ctx.moveTo(px(x), py(y));
        pen = true;
      }
      const m = mode[I(t) * N + k];
      ctx.strokeStyle = (m === 255 ? "#888888" : colourOf(m)) + "80";
      ctx.stroke();
    }
    // targets: unfound (hollow), found (filled green), revisit pending (filled orange)
    for (const [id, x, y] of D.targets) {
      const st = targetState.get(id);
      const pending = st.signals.some(([on, off]) => on <= t && t < off);
      const q = Math.max(3, S * 0.8), x0 = px(x) - q / 2, y0 = py(y) - q / 2;
      ctx.lineWidth = Math.max(1.5, S / 6);
      if (st.found > t) { ctx.strokeStyle = "#d62728"; ctx.strokeRect(x0, y0, q, q); }
      else { ctx.fillStyle = pending ? "#ff9f1c" : "#2ca02c"; ctx.fillRect(x0, y0, q, q); ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.strokeRect(x0, y0, q, q); }
    }
    if (net) drawNetwork();
    // UAVs: a disc in the colour of the mode chosen at step t, a tick for the heading; a
    // dashed red ring for a UAV whose process is down (live) or died lately (replay)
    const r = Math.max(2.5, S * 0.42);
    for (let k = 0; k < N; k++) {
      const i = I(t) * N + k, x = pos[2 * i], y = pos[2 * i + 1];
      if (Number.isNaN(x)) continue;
      const cx = px(x), cy = py(y), d = HEAD[head[i] & 7];
      const len = Math.hypot(d[0], d[1]);
      ctx.fillStyle = colourOf(mode[i]);
      ctx.beginPath(); ctx.arc(cx, cy, r, 0, 2 * Math.PI); ctx.fill();
      ctx.lineWidth = 1; ctx.strokeStyle = "#000"; ctx.stroke();
      if (head[i] !== 255) {
        ctx.lineWidth = Math.max(1.5, S / 6);
        ctx.beginPath();
        ctx.moveTo(cx + (d[0] / len) * r, cy - (d[1] / len) * r);
        ctx.lineTo(cx + (d[0] / len) * (r + S * 0.7), cy - (d[1] / len) * (r + S * 0.7));
        ctx.stroke();
      }
      if (D.leader === k && modes[mode[i]] === "leader") {
        ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5;
        ctx.beginPath(); ctx.arc(cx, cy, r + 3, 0, 2 * Math.PI); ctx.stroke();
      }
      const st = net ? processState("uav " + k) : null;
      if (st && st.state !== "alive") {
        ctx.strokeStyle = st.state === "lost" ? "#555" : "#d00000"; ctx.lineWidth = 2; ctx.setLineDash([3, 2]);
        ctx.beginPath(); ctx.arc(cx, cy, r + 4, 0, 2 * Math.PI); ctx.stroke(); ctx.setLineDash([]);
      }
    }
  }

  // ---- the network: tiles as the processes they are ----
  // An agent's state at the cursor: live, what the orchestrator says now; in a replay, a
  // death within FAULT_SPAN steps before t (a restart resumes the same step, so a replay
  // shows the fault for a while), and lost from its step on.
  const FAULT_SPAN = Math.max(20, Math.round(Math.max(last, D.planned_steps || 0) / 150));
  const HOST_COLOUR = ["#2b4c7e", "#b35806", "#1b7837", "#762a83", "#8c510a", "#01665e", "#c51b7d", "#4d4d4d"];
  const STATE_FILL = { restarting: "rgba(220,0,0,0.30)", lost: "rgba(90,90,90,0.45)" };
  let healthByName = new Map();
  function faultsOf(name) { return faultsByAgent.get(name) || []; }
  function processState(name) {
    if (D.live) { const a = healthByName.get(name); return a ? { state: a[1], agent: a } : null; }
    let state = null;
    for (const e of faultsOf(name)) {
      if (e[0] > t) break;
      if (e[2] === "agent_lost") state = { state: "lost", step: e[0] };
      else if (e[2] === "agent_died" && t - e[0] <= FAULT_SPAN) state = { state: "restarting", step: e[0] };
      else if (e[2] === "agent_restarted" && state && state.state === "restarting") state.recovery = e[4];
    }
    return state;
  }
  function drawNetwork() {
    const fs = Math.max(9, Math.min(12, S * 2));
    ctx.font = `${fs}px sans-serif`; ctx.textAlign = "left"; ctx.textBaseline = "top";
    for (const tl of NET.tiles) {
      const [tx, ty, x0, y0, w, h, host] = tl;
      const X = x0 * S, Y = (H - y0 - h) * S, name = `place ${tx}_${ty}`;
      const st = processState(name);
      if (st && STATE_FILL[st.state]) { ctx.fillStyle = STATE_FILL[st.state]; ctx.fillRect(X, Y, w * S, h * S); }
      const colour = NET.hosts > 1 ? HOST_COLOUR[host % HOST_COLOUR.length] : "#333";
      ctx.strokeStyle = st && st.state === "restarting" ? "#d00000" : colour;
      ctx.lineWidth = st && st.state === "restarting" ? 3 : 1;
      ctx.strokeRect(X + 0.5, Y + 0.5, w * S - 1, h * S - 1);
      let label = `${tx}_${ty}` + (NET.hosts > 1 ? ` h${host}` : "");
      if (st && st.state === "restarting" && !D.live) label += ` killed at ${st.step}` + (st.recovery ? `, back in ${Math.round(st.recovery)} ms` : "");
      else if (st && st.state !== "alive" && D.live) label += ` ${st.state}`;
      const tw = ctx.measureText(label).width;
      ctx.fillStyle = "rgba(255,255,255,0.75)"; ctx.fillRect(X + 2, Y + 2, tw + 4, fs + 2);
      ctx.fillStyle = st && st.state === "restarting" ? "#b00000" : colour; ctx.fillText(label, X + 4, Y + 3);
    }
    ctx.textBaseline = "alphabetic";
  }
  // hover: the UAV or tile under the pointer, and its process
  const tip = $("tip");
  map.addEventListener("mousemove", (ev) => {
    const cx = ev.offsetX / S, cy = H - ev.offsetY / S; // in cells
    let text = null;
    for (let k = 0; k < N && !text; k++) {
      const i = I(t) * N + k, x = pos[2 * i], y = pos[2 * i + 1];
      if (!Number.isNaN(x) && Math.hypot(x + 0.5 - cx, y + 0.5 - cy) < 0.9) text = describeAgent("uav " + k, `uav ${k} at (${+x.toFixed(2)}, ${+y.toFixed(2)})`);
    }
    for (const tl of NET.tiles) {
      if (text) break;
      const [tx, ty, x0, y0, w, h, host] = tl;
      if (cx >= x0 && cx < x0 + w && cy >= y0 && cy < y0 + h) text = describeAgent(`place ${tx}_${ty}`, `place ${tx}_${ty}: cells x ${x0}..${x0 + w - 1}, y ${y0}..${y0 + h - 1}` + (NET.hosts > 1 ? `, host ${host}` : ""));
    }
    if (!text) { tip.hidden = true; return; }
    tip.textContent = text; tip.hidden = false;
    tip.style.left = ev.pageX + 12 + "px"; tip.style.top = ev.pageY + 12 + "px";
  });
  map.addEventListener("mouseleave", () => { tip.hidden = true; });
  function describeAgent(name, head) {
    const parts = [head];
    if (D.live) {
      const a = healthByName.get(name);
      if (a) {
        const [, state, restarts, pid, host, wps, mps, rss] = a;
        parts.push(`${state}, pid ${pid}` + (NET.hosts > 1 ? `, host ${host}` : ""));
        parts.push(`${restarts} restart${restarts === 1 ? "" : "s"}`);
        if (wps != null && name.startsWith("place")) parts.push(`${Math.round(wps)} wake-ups/s, ${Math.round(mps)} messages/s`);
        if (rss) parts.push(`RSS ${(rss / 1024).toFixed(1)} MiB`);
      }
    } else {
      const f = faultsOf(name);
      if (!f.length) parts.push(NET.processes ? "no faults" : "");
      for (const e of f) parts.push(`step ${e[0]}: ${String(e[2]).replace("agent_", "")}` + (e[2] === "agent_restarted" && e[4] ? ` (recovered in ${Math.round(e[4])} ms)` : ""));
    }
    return parts.filter((p) => p).join("\n");
  }

  const legend = $("legend"), lctx = legend.getContext("2d");
  function drawLegend(h) {
    lctx.clearRect(0, 0, legend.width, legend.height);
    if (!h) return;
    const w = legend.width - 20;
    for (let i = 0; i < w; i++) { const c = viridis(i / (w - 1)); lctx.fillStyle = `rgb(${c[0] | 0},${c[1] | 0},${c[2] | 0})`; lctx.fillRect(10 + i, 2, 1, 14); }
    lctx.fillStyle = "#222"; lctx.font = "11px sans-serif";
    const fmt = (v) => (h.log ? "1e" + v.toFixed(1) : Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(2) : v.toPrecision(4));
    lctx.textAlign = "left"; lctx.fillText(fmt(h.lo), 10, 29);
    lctx.textAlign = "center"; lctx.fillText(fmt((h.lo + h.hi) / 2), 10 + w / 2, 29);
    lctx.textAlign = "right"; lctx.fillText(fmt(h.hi), 10 + w, 29);
  }

  // ---- the chart: targets found and coverage against step, a cursor at t ----
  const chart = $("chart"), cctx = chart.getContext("2d");
  const CL = 34, CR = 30, CT = 8, CB = 22;
  let chartImage = null, chartSpan = 1;
  function renderChart() {
    const c = document.createElement("canvas"); c.width = chart.width; c.height = chart.height;
    const g = c.getContext("2d"), w = c.width - CL - CR, h = c.height - CT - CB;
    chartSpan = Math.max(1, D.live ? Math.max(last, D.planned_steps || 1) : last);
    const nt = Math.max(1, D.targets.length);
    g.fillStyle = "#fff"; g.fillRect(0, 0, c.width, c.height);
    g.strokeStyle = "#999"; g.lineWidth = 1; g.strokeRect(CL + 0.5, CT + 0.5, w, h);
    g.fillStyle = "#222"; g.font = "10px sans-serif"; g.textAlign = "right";
    g.fillText("1", CL - 3, CT + 8); g.fillText("0", CL - 3, CT + h);
    g.fillStyle = "#1f77b4"; g.save(); g.translate(10, CT + h / 2); g.rotate(-Math.PI / 2); g.textAlign = "center"; g.fillText("coverage", 0, 0); g.restore();
    g.fillStyle = "#d62728"; g.textAlign = "left"; g.fillText(String(nt), CL + w + 3, CT + 8); g.fillText("0", CL + w + 3, CT + h);
    g.save(); g.translate(c.width - 6, CT + h / 2); g.rotate(Math.PI / 2); g.textAlign = "center"; g.fillText("targets found", 0, 0); g.restore();
    g.fillStyle = "#222"; g.textAlign = "center"; g.fillText("step", CL + w / 2, c.height - 4);
    g.textAlign = "left"; g.fillText("0", CL, c.height - 10); g.textAlign = "right"; g.fillText(String(chartSpan), CL + w, c.height - 10);
    const X = (s) => CL + (s / chartSpan) * w;
    const rows = I(last), every = Math.max(1, Math.floor(rows / (2 * w)));
    g.strokeStyle = "#1f77b4"; g.lineWidth = 1.5; g.beginPath();
    let pen = false;
    for (let j = 0; j <= rows; j += every) { const v = cov[j]; if (Number.isNaN(v)) continue; const y = CT + h - v * h; if (pen) g.lineTo(X(j * K), y); else g.moveTo(X(j * K), y); pen = true; }
    g.stroke();
    g.strokeStyle = "#d62728"; g.beginPath();
    let prev = 0; g.moveTo(X(0), CT + h);
    for (let j = 1; j <= rows; j++) { if (found[j] !== prev) { const y0 = CT + h - (prev / nt) * h, y1 = CT + h - (found[j] / nt) * h; g.lineTo(X(j * K), y0); g.lineTo(X(j * K), y1); prev = found[j]; } }
    g.lineTo(X(last), CT + h - (prev / nt) * h); g.stroke();
    // the faults on the timeline: a red tick for a death, grey for a loss, green for a restart
    const faults = events.filter((e) => e[1] === 5).sort((a, b) => (a[2] === "agent_restarted") - (b[2] === "agent_restarted")).reverse();
    for (const e of faults) {
      g.fillStyle = e[2] === "agent_restarted" ? "#2ca02c" : e[2] === "agent_lost" ? "#666" : "#d00000";
      const x = X(e[0]);
      g.beginPath(); g.moveTo(x - 3.5, CT); g.lineTo(x + 3.5, CT); g.lineTo(x, CT + 7); g.closePath(); g.fill();
    }
    chartImage = c;
  }
  function drawChart() {
    if (!chartImage) renderChart();
    cctx.drawImage(chartImage, 0, 0);
    const w = chart.width - CL - CR, x = CL + (t / chartSpan) * w;
    cctx.strokeStyle = "#000"; cctx.lineWidth = 1; cctx.beginPath(); cctx.moveTo(x + 0.5, CT); cctx.lineTo(x + 0.5, chart.height - CB); cctx.stroke();
  }
  chart.addEventListener("click", (ev) => {
    const w = chart.width - CL - CR;
    seek(Math.round(((ev.offsetX - CL) / w) * chartSpan));
  });

  // ---- events near the cursor ----
  function drawEvents() {
    let lo = 0, hi = events.length;
    while (lo < hi) { const m = (lo + hi) >> 1; if (events[m][0] <= t) lo = m + 1; else hi = m; }
    const from = Math.max(0, lo - 12), to = Math.min(events.length, lo + 6);
    const rows = [];
    for (let i = from; i < to; i++) {
      const e = events[i];
      const cls = (e[0] > t ? "future" : e[0] === t ? "now" : "") + (e[1] === 5 ? " fault" : "");
      rows.push(`<div class="${cls}">step ${e[0]} · ${describe(e).replace(/[<>&]/g, "")}</div>`);
    }
    $("events").innerHTML = rows.length ? rows.join("") : "<div class=future>no events</div>";
  }

  // ---- live health ----
  let health = null, ended = false;
  function drawHealth() {
    if (!D.live) return;
    const el = $("health");
    if (!health) { el.textContent = ended ? "run ended" : "waiting for the run…"; return; }
    // one line for the run; a row only for an agent that is not alive (the map shows the rest)
    const count = { alive: 0, restarting: 0, lost: 0 };
    for (const a of health.agents) count[a[1]] = (count[a[1]] || 0) + 1;
    const rows = health.agents.filter((a) => a[1] !== "alive").map(([name, state, restarts]) => `<tr><td>${name}</td><td class="${state}">${state}</td><td>${restarts ? restarts + " restart" + (restarts > 1 ? "s" : "") : ""}</td></tr>`);
    el.innerHTML = `<div>${ended ? "run ended" : "running"} · step ${health.step} of ${health.steps} · ${health.steps_per_s.toFixed(0)} steps/s · ${health.agents.length} agents: ${count.alive} alive, ${count.restarting} restarting, ${count.lost} lost · ${health.restarts} restarts</div><table>${rows.join("")}</table>`;
  }

  // ---- controls ----
  const slider = $("slider");
  function setLast(l) { last = l; slider.max = String(l); slider.step = String(K); }
  setLast(last);
  function fillLayerMenu() {
    const sel = $("layer"), cur = sel.value || layer;
    sel.textContent = "";
    for (const [v, label] of LAYERS) { const o = document.createElement("option"); o.value = v; o.textContent = label; sel.appendChild(o); }
    sel.value = LAYERS.some((l) => l[0] === cur) ? cur : "none";
  }
  for (const f of D.fields) addField(f);
  if (FR.layers.includes("nav")) addNavLayer();
  fillLayerMenu();
  let net = NET.tiles.length > 1 || (D.live && NET.tiles.length > 0);
  $("net").checked = net;
  $("net-box").hidden = NET.tiles.length <= 1 && !NET.processes;
  $("net").addEventListener("change", () => { net = $("net").checked; draw(); });
  const notes = (D.notes || []).slice();
  $("notes").textContent = notes.join("\n");
  $("notes").hidden = notes.length === 0;
  if (D.incomplete) $("title").textContent += " (incomplete)";
  const keys = $("mode-keys");
  const shown = D.live ? ["info", "random", "target", "escape", "stay", "sweep"].concat(D.leader != null ? ["leader", "follower", "transit"] : []) : modes;
  for (const m of Object.keys(MODE_COLOUR)) {
    if (m !== "start" && shown.includes(m)) {
      const s = document.createElement("span"); s.innerHTML = `<span class="key" style="background:${MODE_COLOUR[m]}"></span>${m}`; keys.appendChild(s);
    }
  }
  const speedSel = $("speed");
  for (const v of [1, 3, 10, 30, 100, 300, 1000, 3000]) { const o = document.createElement("option"); o.value = v; o.textContent = v; speedSel.appendChild(o); }
  speedSel.value = hash.get("speed") || (last > 2000 ? "300" : "30");
  let playing = false, acc = 0, prevT = 0;
  function draw() {
    drawMap(); drawChart(); drawEvents(); drawHealth();
    const j = I(t);
    $("step-label").textContent = `step ${t} / ${last}` + (Number.isNaN(cov[j]) ? "" : ` · found ${found[j]} · coverage ${(100 * cov[j]).toFixed(1)} %`);
  }
  function seek(s) { t = Math.max(0, Math.min(last, s | 0)); t -= t % K; slider.value = String(t); draw(); }
  slider.addEventListener("input", () => { $("follow").checked = false; seek(+slider.value); });
  $("layer").addEventListener("change", () => { layer = $("layer").value; draw(); });
  $("trail").addEventListener("change", () => { trail = Math.max(0, +$("trail").value | 0); draw(); });
  function frame(now) {
    if (!playing) return;
    acc += ((now - prevT) / 1000) * +speedSel.value; prevT = now;
    if (acc >= K) { const k = Math.floor(acc / K) * K; acc -= k; seek(t + k); }
    if (t >= last && !D.live) { playing = false; $("play").textContent = "play"; return; }
    requestAnimationFrame(frame);
  }
  $("play").addEventListener("click", () => {
    playing = !playing; $("play").textContent = playing ? "pause" : "play";
    if (playing) { if (t >= last && !D.live) seek(0); $("follow").checked = false; prevT = performance.now(); acc = 0; requestAnimationFrame(frame); }
  });

  // ---- live: frames from the watcher's server-sent events ----
  if (D.live) {
    $("follow-box").hidden = false;
    const q = new URLSearchParams(location.search);
    const src = new EventSource("events" + (q.get("fields") ? "?fields=" + encodeURIComponent(q.get("fields")) : ""));
    let dirtyChart = false;
    src.addEventListener("step", (ev) => {
      const f = JSON.parse(ev.data);
      const s = f.step;
      grow(s);
      for (const [k, x, y, h, m] of f.moves) { const i = s * N + k; pos[2 * i] = x; pos[2 * i + 1] = y; head[i] = h; mode[i] = modeIndex(m); }
      found[s] = f.found; cov[s] = f.coverage;
      if (f.events.length) { for (const e of f.events) events.push(e); deriveEvents(); }
      if (s > last) setLast(s);
      dirtyChart = true;
      if ($("follow").checked) t = last;
    });
    src.addEventListener("health", (ev) => {
      health = JSON.parse(ev.data);
      healthByName = new Map(health.agents.map((a) => [a[0], a]));
      if (health.network && health.network.tiles && health.network.tiles.length && (NET.tiles.length !== health.network.tiles.length || NET.hosts !== health.network.hosts)) {
        // the tiles as the agents are (the page may have been made before agents.json)
        NET = health.network; $("net-box").hidden = false;
        if (!net) { net = true; $("net").checked = true; }
      }
      for (const [step, name, agent] of health.faults || []) events.push([step, 5, name, agent, 0]);
      if ((health.faults || []).length) { events.sort((a, b) => a[0] - b[0]); deriveEvents(); chartImage = null; }
    });
    src.addEventListener("fields", (ev) => { addField(JSON.parse(ev.data)); heatCache.clear(); bgKey = null; });
    src.addEventListener("end", () => { ended = true; src.close(); draw(); });
    const redraw = () => { if (dirtyChart) { chartImage = null; dirtyChart = false; } if ($("follow").checked) slider.value = String(t); draw(); if (!ended) setTimeout(redraw, 100); };
    setTimeout(redraw, 100);
  }

  // ---- start ----
  if (hash.has("layer")) { layer = hash.get("layer"); $("layer").value = layer; }
  if (hash.has("net")) { net = hash.get("net") === "1"; $("net").checked = net; }
  if (hash.has("trail")) { trail = Math.max(0, +hash.get("trail") | 0); $("trail").value = trail; }
  seek(hash.has("step") ? +hash.get("step") : 0);
  const opened = performance.now();
  if (hash.get("play") === "1") $("play").click();
  if (hash.get("bench") === "1") {
    // Open time (navigation start to the first frame drawn), then every step drawn in turn.
    const t0 = performance.now();
    for (let s = 0; s <= last; s++) seek(s);
    const played = performance.now() - t0;
    const b = $("bench");
    b.hidden = false;
    b.textContent = `open_ms=${opened.toFixed(0)} play_ms=${played.toFixed(0)} frames=${last + 1} ms_per_frame=${(played / (last + 1)).toFixed(3)}`;
    document.title = b.textContent;
  }
})();
