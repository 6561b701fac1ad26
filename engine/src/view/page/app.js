// skyshow's rehearsal view: one WebSocket (/ws) of JSON messages, drawn
// as they come. Everything here is served by the skyshow binary itself.
"use strict";

const view = {
  info: null,
  tick: null,
  connected: false,
  // Milliseconds from a transition in the loop to the page showing it.
  latencies: [],
  transitionsShown: 0,
  messages: 0,
};
window.skyshow = view;

const JOINT_SAMPLES = 300; // 10 s at 30 Hz
const TRACK_S = 2.5;
let joints = [];      // {name, min, max, safe: [], desired: [], canvas, label}
let track = [];       // [{t, x, y}]
let dirty = false;
let fireTimers = {};
// The groups the page draws folded (each one node; the server lays the
// graph out again with them folded: /graph.svg?fold=...).
const folded = new Set();
let foldAsked = 0;

function $(id) { return document.getElementById(id); }
function text(el, s) { if (el) el.textContent = s; }
function fmt(x, d) { return (x === null || x === undefined || !isFinite(x)) ? "–" : x.toFixed(d === undefined ? 2 : d); }
function el(tag, cls, content) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (content !== undefined) e.textContent = content;
  return e;
}

function connect() {
  // A view served beyond loopback asks for its token (the page's URL has
  // it; the cookie it set carries it too).
  const token = new URLSearchParams(location.search).get("token");
  const query = token ? "?token=" + encodeURIComponent(token) : "";
  const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws" + query);
  ws.onopen = () => { view.connected = true; text($("link"), "live"); $("link").classList.remove("down"); };
  ws.onclose = () => {
    view.connected = false;
    text($("link"), "disconnected: the run has ended or the link is down; retrying");
    $("link").classList.add("down");
    setTimeout(connect, 1000);
  };
  ws.onerror = () => {};
  ws.onmessage = (ev) => {
    let m;
    try { m = JSON.parse(ev.data); } catch (e) { return; }
    view.messages++;
    switch (m.type) {
      case "hello": onHello(m); break;
      case "tick": onTick(m); break;
      case "transition": onTransition(m); break;
      case "log": addLog(m); break;
      case "reload": onReload(m); break;
    }
  };
}

function onHello(m) {
  const info = m.info;
  if (info) {
    view.info = info;
    text($("show-name"), info.show + " (" + info.path + ")");
    for (const g of [...folded]) if (!(info.groups || []).includes(g)) folded.delete(g);
    showGraph(info.graph_svg);
    if (folded.size) askFolded();
    buildJoints(info.joints);
  }
  $("history").replaceChildren();
  for (const t of (m.history || [])) addHistory(t);
  $("log").replaceChildren();
  for (const l of (m.log || [])) addLog(l);
  onReload(m.reload);
  if (m.tick) onTick(m.tick);
}

// The drawing in the page, with what it says about its layout, and the
// running state and waiting edges marked again.
function showGraph(svg) {
  $("graph").innerHTML = svg;
  const root = $("graph").querySelector("svg");
  const note = root ? root.getAttribute("data-note") : null;
  const engine = root ? root.getAttribute("data-engine") : null;
  text($("graph-note"), note ? note : (engine ? "laid out by Graphviz's " + engine + "; click a group's name to fold it into one node" : ""));
  $("graph-note").classList.toggle("warn", !!note);
  if (view.tick) {
    markActive(view.tick.state);
    markLive(view.tick.waiting);
  }
}

// The nodes that show state `name`: its box, or its folded group's.
function stateNodes(name) {
  const out = [];
  for (const g of $("graph").querySelectorAll(".state")) {
    if (g.dataset.state === name || (g.dataset.states && g.dataset.states.split(" ").includes(name))) out.push(g);
  }
  return out;
}

function markActive(name) {
  const svg = $("graph");
  for (const g of svg.querySelectorAll(".state.active")) g.classList.remove("active");
  for (const g of stateNodes(name)) g.classList.add("active");
}

function markLive(w) {
  const svg = $("graph");
  for (const e of svg.querySelectorAll(".edge.live")) e.classList.remove("live");
  if (!w) return;
  for (const e of svg.querySelectorAll(".edge")) {
    // A group's transition waits in each of the group's states.
    if (e.dataset.from === w.state || (e.dataset.members || "").split(" ").includes(w.state)) e.classList.add("live");
  }
}

// Asks the server for the graph with the folded groups folded.
function askFolded() {
  const info = view.info;
  if (!info) return;
  const asked = ++foldAsked;
  const version = info.version;
  if (!folded.size) { showGraph(info.graph_svg); return; }
  fetch("/graph.svg?fold=" + [...folded].map(encodeURIComponent).join(","), { cache: "no-store" })
    .then((r) => r.ok ? r.text().then((svg) => [r.headers.get("x-skyshow-version"), svg]) : r.text().then((t) => { throw new Error(t.trim()); }))
    .then(([v, svg]) => {
      // Only the last answer, and only for the version the page shows.
      if (asked !== foldAsked || !view.info || String(view.info.version) !== v || view.info.version !== version) return;
      showGraph(svg);
    })
    .catch((e) => { text($("graph-note"), "folding: " + e.message); $("graph-note").classList.add("warn"); });
}

function toggleFold(group) {
  if (folded.has(group)) folded.delete(group); else folded.add(group);
  view.folded = [...folded];
  askFolded();
}

function buildJoints(list) {
  const box = $("joints");
  box.replaceChildren();
  joints = list.map((j) => {
    const d = el("div", "joint");
    const label = el("div", "name", j.name);
    const c = document.createElement("canvas");
    c.width = 230; c.height = 46;
    d.append(label, c);
    box.append(d);
    return { name: j.name, min: j.min_rad, max: j.max_rad, safe: [], desired: [], canvas: c, label: label };
  });
}

function onTick(t) {
  view.tick = t;
  text($("state"), t.state);
  text($("clock"), fmt(t.t_s, 1) + " s");
  text($("timing"), "missed ticks " + t.missed_ticks + (t.dropped ? ", view dropped " + t.dropped : "") + ", late " + fmt(t.late_ms, 1) + " ms");
  const active = $("graph").querySelector(".state.active");
  if (!active || (active.dataset.state !== t.state && !(active.dataset.states || "").split(" ").includes(t.state))) {
    markActive(t.state);
  }
  if (t.ball_m) track.push({ t: t.t_s, x: t.ball_m[0], y: t.ball_m[1] });
  while (track.length && track[0].t < t.t_s - TRACK_S) track.shift();
  for (let i = 0; i < joints.length; i++) {
    const j = joints[i];
    j.safe.push(t.safe_rad[i]);
    j.desired.push(t.desired_rad[i]);
    if (j.safe.length > JOINT_SAMPLES) { j.safe.shift(); j.desired.shift(); }
  }
  drawWaiting(t.waiting);
  drawVars(t.vars);
  if (t.missed_ticks > 0) $("timing-help").classList.add("shown");
  if (!dirty) { dirty = true; requestAnimationFrame(draw); }
}

// The show's vars and their values now (its memory: docs/SHOWS.md).
function drawVars(vars) {
  const body = $("vars").tBodies[0];
  if (!vars || !vars.length) {
    body.replaceChildren(el("tr", "", ""));
    body.firstChild.append(el("td", "", "the show has no vars"));
    return;
  }
  body.replaceChildren(...vars.map(([name, value]) => {
    const tr = el("tr");
    tr.append(el("td", "", name), el("td", "value", value));
    return tr;
  }));
}

function whyNot(s) {
  switch (s.kind) {
    case "fired": return "fired, to " + s.to;
    case "event_not_raised": return "waiting for the event " + s.event;
    case "time_left": return "timer: " + fmt(s.left_s) + " s left";
    case "no_prediction": return "no catch predicted yet";
    case "catch_time_left": return "catch time: " + fmt(s.left_s) + " s left";
    case "guard_false": return "guard false";
    case "guard_failed": return "guard failed: " + s.error;
    case "not_tried": return "not tried: " + s.because;
    case "holding": return "resting in the fallback: " + fmt(s.left_s) + " s left";
    default: return s.kind;
  }
}

function drawWaiting(w) {
  const body = $("waiting").tBodies[0];
  if (!w) { body.replaceChildren(); text($("waiting-state"), "…"); return; }
  text($("waiting-state"), w.state);
  const rows = [];
  for (const t of w.transitions) {
    const tr = el("tr", t.status.kind === "fired" ? "fired" : "");
    const what = el("td");
    what.append(el("code", "", t.trigger));
    if (t.guard) { what.append(" if "); what.append(el("code", "", t.guard)); }
    what.append(el("div", "at", t.at));
    const why = el("td", "", whyNot(t.status));
    if (t.status.kind === "guard_false" && t.status.reads.length) {
      why.append(el("div", "reads", t.status.reads.map((r) => r[0] + " = " + r[1]).join(", ")));
    }
    tr.append(what, el("td", "", t.to.join(" | ")), why);
    rows.push(tr);
  }
  body.replaceChildren(...rows);
  // The edges that wait now, drawn in blue.
  markLive(w);
}

function onTransition(m) {
  addHistory(m);
  const svg = $("graph");
  for (const e of svg.querySelectorAll(".edge")) {
    const match = m.at ? (e.dataset.at === m.at && e.dataset.to === m.to) : false;
    if (match) {
      e.classList.add("fired");
      const id = e.id;
      clearTimeout(fireTimers[id]);
      fireTimers[id] = setTimeout(() => e.classList.remove("fired"), 1500);
    }
  }
  text($("state"), m.to);
  markActive(m.to);
  requestAnimationFrame(() => {
    view.transitionsShown++;
    if (m.wall_unix_ms) {
      view.latencies.push(Date.now() - m.wall_unix_ms);
      if (view.latencies.length > 10000) view.latencies.shift();
    }
  });
}

function addHistory(t) {
  const tags = (t.to_tags && t.to_tags.length) ? " [" + t.to_tags.join(", ") + "]" : "";
  const li = el("li", "", fmt(t.t_s, 2) + " s  " + t.from + " → " + t.to + tags + "  (" + t.reason + ")");
  if (t.at) li.append(" ", el("span", "at", t.at));
  const list = $("history");
  list.prepend(li);
  while (list.children.length > 200) list.lastChild.remove();
}

function addLog(l) {
  const first = String(l.text);
  const cls = first.includes(": error:") ? "error" : (first.startsWith("script") ? "script" : "");
  const li = el("li", cls, fmt(l.t_s, 2) + " s  " + first);
  const list = $("log");
  list.append(li);
  while (list.children.length > 300) list.firstChild.remove();
  list.scrollTop = list.scrollHeight;
}

function onReload(r) {
  const box = $("disk");
  const diags = $("diagnostics");
  if (!r) { box.className = "ok"; text($("disk-status"), "the files on disk load"); diags.replaceChildren(); showVersion(null); return; }
  showVersion(r);
  if (!r.disk) {
    box.className = "ok";
    text($("disk-status"), "the files on disk load; version " + r.version + " runs, loaded at " + fmt(r.running_since_s, 1) + " s");
    diags.replaceChildren();
    return;
  }
  box.className = "broken";
  text($("disk-status"), "the files on disk are broken since " + fmt(r.disk.broken_since_s, 1) + " s: version " + r.version + ", loaded at " + fmt(r.running_since_s, 1) + " s, keeps running");
  const items = [];
  for (const d of r.disk.diagnostics) {
    const div = el("div", "diag");
    div.append(el("span", "where", d.file + ":" + d.line + ":" + d.col), " " + d.severity + ": " + d.message);
    if (d.excerpt.length) {
      const pre = el("pre");
      for (const [n, line] of d.excerpt) {
        const row = el("span", n === d.line ? "row hit" : "row", String(n).padStart(4) + " | " + line);
        pre.append(row);
      }
      div.append(pre);
    }
    items.push(div);
  }
  if (!items.length) items.push(el("pre", "", r.disk.text));
  diags.replaceChildren(...items);
}

function showVersion(r) {
  const info = view.info;
  if (!info) return;
  const v = r ? r.version : info.version;
  const since = r ? r.running_since_s : info.loaded_at_s;
  text($("version"), "version " + v + " (loaded at " + fmt(since, 1) + " s)");
}

function draw() {
  dirty = false;
  drawPlane();
  drawJoints();
}

function drawPlane() {
  const c = $("plane");
  const g = c.getContext("2d");
  const info = view.info, t = view.tick;
  g.clearRect(0, 0, c.width, c.height);
  // Top view: up is +x (toward the guest), left is +y.
  let x0 = -0.2, x1 = 1.0, y0 = -0.8, y1 = 0.8;
  const r = info && info.region;
  if (r && r.rows.length) {
    x0 = r.x0_m - 0.15; x1 = r.x0_m + r.rows[0].length * r.cell_m + 0.15;
    y0 = r.y0_m - 0.15; y1 = r.y0_m + r.rows.length * r.cell_m + 0.15;
  }
  const scale = Math.min(c.height / (x1 - x0), c.width / (y1 - y0));
  const px = (x, y) => [c.width / 2 - (y - (y0 + y1) / 2) * scale, c.height / 2 - (x - (x0 + x1) / 2) * scale];
  if (r) {
    g.fillStyle = "#cfe8cf";
    for (let j = 0; j < r.rows.length; j++) {
      for (let i = 0; i < r.rows[j].length; i++) {
        if (r.rows[j][i] !== "1") continue;
        const [sx, sy] = px(r.x0_m + i * r.cell_m, r.y0_m + j * r.cell_m);
        const s = r.cell_m * scale;
        g.fillRect(sx - s / 2, sy - s / 2, s + 0.5, s + 0.5);
      }
    }
  }
  // Axes through the figure (the world's origin), ticks every 0.1 m,
  // labelled every 0.5 m, and a 0.5 m scale bar.
  g.strokeStyle = "#99a"; g.lineWidth = 1;
  const [ox, oy] = px(0, 0);
  g.beginPath();
  g.moveTo(ox, c.height); g.lineTo(ox, 0);      // the x axis, up
  g.moveTo(0, oy); g.lineTo(c.width, oy);       // the y axis, across
  g.stroke();
  g.fillStyle = "#556"; g.font = "10px sans-serif";
  const labels = [];
  const ticks = (lo, hi, along) => {
    for (let v = Math.ceil(lo * 10) / 10; v <= hi + 1e-9; v += 0.1) {
      const major = Math.abs(v * 2 - Math.round(v * 2)) < 1e-6;
      const n = major ? 5 : 2.5;
      const [sx, sy] = along === "x" ? px(v, 0) : px(0, v);
      g.beginPath();
      if (along === "x") { g.moveTo(sx - n, sy); g.lineTo(sx + n, sy); } else { g.moveTo(sx, sy - n); g.lineTo(sx, sy + n); }
      g.stroke();
      if (major && Math.abs(v) > 1e-6) {
        const label = v.toFixed(1);
        if (along === "x") g.fillText(label, sx + 7, sy + 3); else g.fillText(label, sx - 8, sy + 14);
        labels.push(along + " " + label);
      }
    }
  };
  ticks(x0, x1, "x");
  ticks(y0, y1, "y");
  g.font = "11px sans-serif";
  g.fillText("x (m) toward the guest ↑", Math.min(ox + 8, c.width - 150), 12);
  g.fillText("← y (m)", 6, Math.max(oy - 6, 12));
  const bar = 0.5 * scale;
  g.strokeStyle = "#334"; g.lineWidth = 2;
  g.beginPath(); g.moveTo(c.width - 10 - bar, c.height - 10); g.lineTo(c.width - 10, c.height - 10); g.stroke();
  g.fillText("0.5 m", c.width - 10 - bar / 2 - 14, c.height - 14);
  g.lineWidth = 1;
  // What was drawn where, for a test to look at the canvas there.
  view.plane = { origin_px: [ox, oy], bar_px: [c.width - 10 - bar, c.height - 10, c.width - 10, c.height - 10], bar_m: 0.5, scale_px_per_m: scale, tick_labels: labels };
  if (track.length) {
    g.fillStyle = "#888";
    for (const p of track) { const [sx, sy] = px(p.x, p.y); g.fillRect(sx - 1.5, sy - 1.5, 3, 3); }
  }
  const dot = (p, color, rad) => {
    if (!p) return;
    const [sx, sy] = px(p[0], p[1]);
    g.fillStyle = color; g.beginPath(); g.arc(sx, sy, rad, 0, 2 * Math.PI); g.fill();
  };
  if (t) {
    dot(t.hand_m, "#2a2", 6);
    dot(t.hand_target_m, "#36c", 4);
    if (t.catch) {
      const [sx, sy] = px(t.catch.x_m, t.catch.y_m);
      g.strokeStyle = "#e50"; g.lineWidth = 2.5;
      g.beginPath(); g.moveTo(sx - 7, sy - 7); g.lineTo(sx + 7, sy + 7); g.moveTo(sx + 7, sy - 7); g.lineTo(sx - 7, sy + 7); g.stroke();
    }
    const target = t.hand_target_m
      ? "; hand target (" + fmt(t.hand_target_m[0]) + ", " + fmt(t.hand_target_m[1]) + ", " + fmt(t.hand_target_m[2]) + ") m"
      : "; no hand target";
    text($("catch-text"), (t.catch
      ? "predicted catch at (" + fmt(t.catch.x_m) + ", " + fmt(t.catch.y_m) + ") m in " + fmt(t.catch.in_s) + " s" + (t.catch.frozen ? " (frozen)" : "")
      : "no catch predicted; plane z = " + fmt(info ? info.plane_z_m : null) + " m") + target);
  }
}

function drawJoints() {
  const t = view.tick;
  for (let i = 0; i < joints.length; i++) {
    const j = joints[i];
    const c = j.canvas, g = c.getContext("2d");
    g.clearRect(0, 0, c.width, c.height);
    const span = Math.max(j.max - j.min, 1e-6);
    const lo = j.min - 0.1 * span, hi = j.max + 0.1 * span;
    const y = (v) => c.height - ((v - lo) / (hi - lo)) * c.height;
    g.strokeStyle = "#c33"; g.lineWidth = 1;
    g.beginPath(); g.moveTo(0, y(j.max)); g.lineTo(c.width, y(j.max)); g.moveTo(0, y(j.min)); g.lineTo(c.width, y(j.min)); g.stroke();
    const line = (data, color, width) => {
      g.strokeStyle = color; g.lineWidth = width; g.beginPath();
      for (let k = 0; k < data.length; k++) {
        const x = (k + JOINT_SAMPLES - data.length) * c.width / JOINT_SAMPLES;
        const v = Math.min(Math.max(data[k], lo), hi);
        if (k === 0) g.moveTo(x, y(v)); else g.lineTo(x, y(v));
      }
      g.stroke();
    };
    line(j.desired, "#36c", 1);
    line(j.safe, "#2a2", 1.6);
    const n = j.safe.length;
    const held = n > 0 && Math.abs(j.desired[n - 1] - j.safe[n - 1]) > 0.02;
    j.label.classList.toggle("held", held);
    j.label.textContent = j.name + "  " + (n ? fmt(j.safe[n - 1]) : "–") + " rad  [" + fmt(j.min) + ", " + fmt(j.max) + "]" + (held ? "  held back " + fmt(j.desired[n - 1] - j.safe[n - 1]) : "");
  }
}

// A click on a group's name folds it; a click on a folded group opens it.
$("graph").addEventListener("click", (ev) => {
  const fold = ev.target.closest(".group .fold");
  const node = ev.target.closest(".state.folded");
  const g = fold ? fold.closest(".group") : node;
  if (g && g.dataset.group) toggleFold(g.dataset.group);
});

connect();
