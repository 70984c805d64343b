"""The interactive HTML viewer of a run log: one self-contained page (inline script, no network,
no server) that plays one env's shapes (scene.Scene) frame by frame with the Canvas 2D API, so it
opens in any browser, headless and without a GPU included. This module owns the page: the
perspective orbit camera, the checker ground, the base trail, the shading of spheres, capsules and
boxes drawn back to front, and the play/pause button, time slider and label.
"""
from __future__ import annotations

import json
import os

from .scene import Scene


def page(data: dict) -> str:
    """The HTML text of the viewer showing `data` (Scene.describe() plus 'fps')."""
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    return _HTML.replace("/*DATA*/null", text)


def write_html(log, out=None, env=0, fps=30.0, seconds=None) -> str:
    """Write the viewer of env `env` of the run log `log` (frames at `fps`, the first `seconds`
    or all) to `out` (default: the log's path with .html), atomically; return the path."""
    scene = Scene(log, envs=(env,), fps=fps, seconds=seconds)
    out = os.fspath(out) if out is not None else os.path.splitext(os.fspath(log))[0] + ".html"
    tmp = out + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(page({**scene.describe(), "fps": float(fps)}))
    os.replace(tmp, out)
    return out


_HTML = r"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>taichi-so viewer</title>
<style>
  html, body { margin: 0; height: 100%; overflow: hidden; background: #b8b8b8; font: 13px sans-serif; }
  #label { white-space: pre; }
  canvas { position: fixed; left: 0; top: 0; width: 100%; height: 100%; cursor: grab; }
  #bar { position: fixed; left: 0; right: 0; bottom: 0; display: flex; gap: 10px; align-items: center;
         padding: 6px 10px; background: rgba(30, 30, 30, 0.55); color: #eee; }
  #slider { flex: 1; accent-color: #e8e8e8; }   /* grey, so no control shares a shape colour */
  button { width: 60px; }
</style></head>
<body>
<canvas id="view"></canvas>
<div id="bar"><button id="play">pause</button><input id="slider" type="range" min="0" step="1" value="0">
  <span id="label"></span></div>
<script>
"use strict";
const D = /*DATA*/null;
const E = D.envs[0], T = D.times.length, S = D.kinds.length;

// ---- small vector helpers (arrays of 3)
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const len = a => Math.sqrt(dot(a, a));
const unit = a => mul(a, 1 / (len(a) || 1));

// ---- lighting: a fixed light direction (from above the first view's upper left), Lambert with some ambient
const LIGHT = unit([-0.6, -0.3, 0.75]), AMB = 0.35, DIF = 0.7;
const shade = n => AMB + DIF * Math.max(0, dot(n, LIGHT));
const rgb = (c, s) => "rgb(" + c.map(v => Math.round(255 * Math.min(1, Math.max(0, v * s)))).join(",") + ")";

// ---- per frame: centre and size of each shape, the body's centre, a smoothed camera target
function centre(k, s) {
  const a = E.a[k][s];
  return D.kinds[s] === "capsule" ? mul(add(a, E.b[k][s]), 0.5) : a;
}
function size(k, s) {
  if (D.kinds[s] === "box") return len(E.b[k][s]);
  if (D.kinds[s] === "capsule") return E.radius[s] + len(sub(E.b[k][s], E.a[k][s])) / 2;
  return E.radius[s];
}
const body = [];
for (let k = 0; k < T; k++) {
  let c = [0, 0, 0];
  for (let s = 0; s < S; s++) c = add(c, centre(k, s));
  body.push(S ? mul(c, 1 / S) : E.trail[k].slice());
}
let extent = 0.3;                       // the body's radius in frame 0 [m]
for (let s = 0; s < S; s++) extent = Math.max(extent, len(sub(centre(0, s), body[0])) + size(0, s));
const HALF = Math.max(1, Math.round(D.fps / 2));   // the target averages the centre over +-0.5 s
const target = body.map((_, k) => {
  let c = [0, 0, 0], n = 0;
  for (let j = Math.max(0, k - HALF); j <= Math.min(T - 1, k + HALF); j++, n++) c = add(c, body[j]);
  return mul(c, 1 / n);
});
const CELL = Math.pow(2, Math.round(Math.log2(extent)));   // ground checker size [m]

// ---- camera: orbits the target; azimuth, elevation, distance
const cam = { az: -2.2, el: 0.42, dist: 5 * extent };
const FOV = 0.8, NEAR = 0.02;
const canvas = document.getElementById("view"), ctx = canvas.getContext("2d");
let W = 0, H = 0;
function resize() {
  const r = window.devicePixelRatio || 1;
  W = window.innerWidth; H = window.innerHeight;
  canvas.width = W * r; canvas.height = H * r;
  ctx.setTransform(r, 0, 0, r, 0, 0);
  dirty = true;
}
function camera(t) {
  const ce = Math.cos(cam.el), back = [ce * Math.cos(cam.az), ce * Math.sin(cam.az), Math.sin(cam.el)];
  const fwd = mul(back, -1), right = unit(cross(fwd, [0, 0, 1])), up = cross(right, fwd);
  return { eye: add(t, mul(back, cam.dist)), fwd, right, up, F: H / (2 * Math.tan(FOV / 2)) };
}
// world point -> [screen x, screen y, depth], or null behind the camera
function project(c, p) {
  const d = sub(p, c.eye), z = dot(d, c.fwd);
  if (z < NEAR) return null;
  return [W / 2 + c.F * dot(d, c.right) / z, H / 2 - c.F * dot(d, c.up) / z, z];
}
function polygon(pts, fill) {
  ctx.beginPath();
  pts.forEach((p, i) => i ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1]));
  ctx.closePath(); ctx.fillStyle = fill; ctx.fill();
}

// ---- ground: a checker of world-fixed cells around the target, fading into the background
const FOG = [0.72, 0.72, 0.72];   // the background colour, which far cells fade into
function drawGround(c, t) {
  const gz = D.ground_z, N = Math.ceil(10 * extent / CELL) + 8, R = N * CELL;
  const i0 = Math.floor(t[0] / CELL), j0 = Math.floor(t[1] / CELL);
  for (let i = i0 - N; i <= i0 + N; i++) for (let j = j0 - N; j <= j0 + N; j++) {
    const x = i * CELL, y = j * CELL;
    const far = Math.hypot(x + CELL / 2 - t[0], y + CELL / 2 - t[1]) / R;
    if (far > 1) continue;
    const q = [[x, y], [x + CELL, y], [x + CELL, y + CELL], [x, y + CELL]].map(p => project(c, [p[0], p[1], gz]));
    if (q.some(p => !p)) continue;
    const g = (i + j) & 1 ? 0.78 : 0.66, f = Math.min(1, far * far);
    polygon(q, rgb([g + (FOG[0] - g) * f, g + (FOG[1] - g) * f, g + (FOG[2] - g) * f], 1));
  }
}
// the base path on the ground up to frame k
function drawTrail(c, k) {
  ctx.beginPath();
  let on = false;
  for (let j = 0; j <= k; j++) {
    const p = project(c, [E.trail[j][0], E.trail[j][1], D.ground_z + 0.002]);
    if (!p) { on = false; continue; }
    on ? ctx.lineTo(p[0], p[1]) : ctx.moveTo(p[0], p[1]);
    on = true;
  }
  ctx.strokeStyle = "rgb(250,250,250)"; ctx.lineWidth = 3; ctx.lineJoin = ctx.lineCap = "round"; ctx.stroke();
}
// a soft shadow under each shape: a dark disc in the ground plane
function drawShadows(c, k) {
  for (let s = 0; s < S; s++) {
    if (D.kinds[s] === "capsule") {          // a capsule's shadow: a thick line under its axis
      const pa = project(c, [E.a[k][s][0], E.a[k][s][1], D.ground_z + 0.001]);
      const pb = project(c, [E.b[k][s][0], E.b[k][s][1], D.ground_z + 0.001]);
      if (!pa || !pb) continue;
      ctx.beginPath(); ctx.moveTo(pa[0], pa[1]); ctx.lineTo(pb[0], pb[1]);
      ctx.strokeStyle = "rgba(0,0,0,0.16)"; ctx.lineCap = "round";
      ctx.lineWidth = Math.max(1, c.F * 1.8 * E.radius[s] / Math.min(pa[2], pb[2])); ctx.stroke();
      continue;
    }
    const m = centre(k, s), r = size(k, s) * 0.9, pts = [];
    for (let i = 0; i < 24; i++) {
      const a = i / 24 * 2 * Math.PI;
      pts.push(project(c, [m[0] + r * Math.cos(a), m[1] + r * Math.sin(a), D.ground_z + 0.001]));
    }
    if (!pts.some(p => !p)) polygon(pts, "rgba(0,0,0,0.16)");
  }
}

// ---- shapes; each pushes {depth, draw} items, drawn far to near (painter's algorithm)
function sphere(c, k, s, items) {
  const p = project(c, E.a[k][s]);
  if (!p) return;
  const R = c.F * E.radius[s] / p[2], col = D.color[s];
  const lx = dot(LIGHT, c.right), ly = -dot(LIGHT, c.up);   // the light seen on the screen
  items.push({ depth: len(sub(E.a[k][s], c.eye)), draw: () => {
    const g = ctx.createRadialGradient(p[0] + 0.5 * R * lx, p[1] + 0.5 * R * ly, 0.05 * R, p[0], p[1], R);
    g.addColorStop(0, rgb(col, AMB + DIF)); g.addColorStop(1, rgb(col, 0.8 * AMB));
    ctx.beginPath(); ctx.arc(p[0], p[1], R, 0, 2 * Math.PI); ctx.fillStyle = g; ctx.fill();
  } });
}
function capsule(c, k, s, items) {
  const a = E.a[k][s], b = E.b[k][s], pa = project(c, a), pb = project(c, b);
  if (!pa || !pb) return;
  const r = E.radius[s], ra = c.F * r / pa[2], rb = c.F * r / pb[2], col = D.color[s];
  const l = Math.hypot(pb[0] - pa[0], pb[1] - pa[1]) || 1e-9;
  const nx = -(pb[1] - pa[1]) / l, ny = (pb[0] - pa[0]) / l;     // across the axis on the screen
  // the tube's normals across it, from one silhouette through the camera-facing side to the other
  const m = mul(add(a, b), 0.5), view = unit(sub(c.eye, m)), axis = unit(sub(b, a));
  let side = cross(axis, view);
  side = len(side) < 1e-6 ? c.right : unit(side);
  if (dot(side, c.right) * nx - dot(side, c.up) * ny < 0) side = mul(side, -1);
  const front = unit(cross(cross(axis, view), axis));
  const face = dot(front, view) < 0 ? mul(front, -1) : front;
  items.push({ depth: len(sub(m, c.eye)), draw: () => {
    const mx = (pa[0] + pb[0]) / 2, my = (pa[1] + pb[1]) / 2, rm = (ra + rb) / 2;
    const g = ctx.createLinearGradient(mx - nx * rm, my - ny * rm, mx + nx * rm, my + ny * rm);
    for (let i = 0; i <= 8; i++) {
      const u = i / 4 - 1, n = add(mul(side, u), mul(face, Math.sqrt(1 - u * u)));
      g.addColorStop(i / 8, rgb(col, shade(n)));
    }
    ctx.fillStyle = g;
    for (const [p, rr] of [[pa, ra], [pb, rb]]) { ctx.beginPath(); ctx.arc(p[0], p[1], rr, 0, 2 * Math.PI); ctx.fill(); }
    polygon([[pa[0] + nx * ra, pa[1] + ny * ra], [pb[0] + nx * rb, pb[1] + ny * rb],
             [pb[0] - nx * rb, pb[1] - ny * rb], [pa[0] - nx * ra, pa[1] - ny * ra]], g);
  } });
}
function box(c, k, s, items) {
  const o = E.a[k][s], h = E.b[k][s], R = E.rot[k][s], col = D.color[s];
  const ax = [0, 1, 2].map(j => [R[0][j], R[1][j], R[2][j]]);   // the box's axes: columns of rot
  for (let j = 0; j < 3; j++) for (const sg of [-1, 1]) {
    const n = mul(ax[j], sg), fc = add(o, mul(n, h[j]));
    if (dot(n, sub(c.eye, fc)) <= 0) continue;                   // back face
    const u = mul(ax[(j + 1) % 3], h[(j + 1) % 3]), v = mul(ax[(j + 2) % 3], h[(j + 2) % 3]);
    const q = [add(add(fc, u), v), add(sub(fc, u), v), sub(sub(fc, u), v), sub(add(fc, u), v)].map(p => project(c, p));
    if (q.some(p => !p)) continue;
    const fill = rgb(col, shade(n));
    items.push({ depth: len(sub(fc, c.eye)), draw: () => {
      polygon(q, fill); ctx.strokeStyle = fill; ctx.lineWidth = 1; ctx.stroke();   // the stroke hides seams
    } });
  }
}
const DRAW = { sphere, capsule, box };

// ---- one picture of frame k
function draw(k) {
  ctx.fillStyle = rgb(FOG, 1); ctx.fillRect(0, 0, W, H);
  const c = camera(target[k]);
  drawGround(c, target[k]);
  drawTrail(c, k);
  drawShadows(c, k);
  const items = [];
  for (let s = 0; s < S; s++) DRAW[D.kinds[s]](c, k, s, items);
  items.sort((p, q) => q.depth - p.depth).forEach(it => it.draw());
}

// ---- controls and playback
const button = document.getElementById("play"), slider = document.getElementById("slider");
const label = document.getElementById("label");
slider.max = T - 1;
let frame = 0, playing = true, last = null, acc = 0, dirty = true;
function show(k) { frame = k; slider.value = k; dirty = true; }
button.onclick = () => { playing = !playing; button.textContent = playing ? "pause" : "play"; last = null; };
slider.oninput = () => { playing = false; button.textContent = "play"; show(+slider.value); };
let drag = null;
canvas.onpointerdown = e => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); };
canvas.onpointerup = () => { drag = null; };
canvas.onpointermove = e => {
  if (!drag) return;
  cam.az -= (e.clientX - drag[0]) * 0.01;
  cam.el = Math.min(1.5, Math.max(0.03, cam.el + (e.clientY - drag[1]) * 0.01));
  drag = [e.clientX, e.clientY]; dirty = true;
};
canvas.onwheel = e => {
  e.preventDefault();
  cam.dist = Math.min(200 * extent, Math.max(0.5 * extent, cam.dist * Math.exp(e.deltaY * 0.001)));
  dirty = true;
};
window.onresize = resize;
function tick(now) {
  if (playing && last !== null && T > 1) {
    acc += (now - last) / 1000 * D.fps;              // frames due since the last tick
    const n = Math.floor(acc);
    if (n) { acc -= n; show((frame + n) % T); }
  }
  last = now;
  if (dirty) {
    draw(frame); dirty = false;
    label.textContent = D.body + "   t = " + D.times[frame].toFixed(2) + " s   " + E.label +
      "   (drag: orbit, wheel: zoom)";
  }
  requestAnimationFrame(tick);
}
resize();
requestAnimationFrame(tick);
</script>
</body></html>
"""
