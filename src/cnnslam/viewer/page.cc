// The viewer's page: three.js (global THREE, r111 as Debian ships it) with OrbitControls; polls /api/state,
// redraws the trajectory (every frame, re-placed after each optimisation), the key-frames as frustums and
// the points (the global model where the run reports one, live or final); shows the current frame, the counts
// and, with semantic labels, the classes' legend.
#include "cnnslam/viewer/web_server.h"

namespace cnnslam::viewer {

const char* viewerPage() {
  return R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>cnnslam</title>
<style>
  html, body { margin: 0; height: 100%; overflow: hidden; background: #101418; font: 13px sans-serif; color: #dde; }
  #panel { position: absolute; left: 10px; top: 10px; background: rgba(0,0,0,0.6); padding: 8px 10px; border-radius: 4px; }
  #panel b { color: #fff; }
  #frame { position: absolute; left: 10px; bottom: 10px; max-width: 320px; border: 2px solid #444; display: none; }
  #frame.lost { border-color: #e33; }
  #frame.tracked { border-color: #3c3; }
  #classes { display: none; margin-top: 6px; }
  #classes button { font: inherit; color: #dde; background: #333; border: 1px solid #666; border-radius: 3px; }
  #legend span.swatch { display: inline-block; width: 10px; height: 10px; margin: 0 4px 0 8px; }
</style></head>
<body>
<div id="panel"><b>cnnslam</b> <span id="status">connecting</span><br>
frames <span id="frames">0</span> &middot; key-frames <span id="kfs">0</span> &middot; lost <span id="lost">0</span>
&middot; <span id="fps">0</span> fps<br>points <span id="points">0</span> <span id="model"></span> &middot; <span id="tracking"></span>
<div id="classes"><button id="colouring" type="button">colour by class</button><div id="legend"></div></div></div>
<img id="frame" alt="current frame">
<script src="/three.min.js"></script>
<script src="/OrbitControls.js"></script>
<script>
"use strict";
const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.setClearColor(0x101418);
document.body.appendChild(renderer.domElement);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(60, window.innerWidth / window.innerHeight, 0.01, 1000);
camera.up.set(0, -1, 0);  // camera frames: y points down
camera.position.set(0, -2, -3);
const controls = new THREE.OrbitControls(camera, renderer.domElement);

// The trajectory: a line and a dot per frame, in one colour the page uses for nothing else.
const TRAJECTORY = 0xff3300;
const trajGeom = new THREE.BufferGeometry();
const trajLine = new THREE.Line(trajGeom, new THREE.LineBasicMaterial({ color: TRAJECTORY }));
const trajDots = new THREE.Points(trajGeom, new THREE.PointsMaterial({ color: TRAJECTORY, size: 4, sizeAttenuation: false }));
scene.add(trajLine, trajDots);
const frustGeom = new THREE.BufferGeometry();
scene.add(new THREE.LineSegments(frustGeom, new THREE.LineBasicMaterial({ color: 0x3399ff })));
const pointGeom = new THREE.BufferGeometry();
scene.add(new THREE.Points(pointGeom, new THREE.PointsMaterial({ size: 2, sizeAttenuation: false, vertexColors: THREE.VertexColors })));

// ?colour=class: the model by class from the start (a link to that view).
let fitted = false, pointsAt = -1, pointsBusy = false, lastPointsFetch = 0, legendShown = "";
let byClass = new URLSearchParams(window.location.search).get("colour") === "class";
function colouringLabel() {
  document.getElementById("colouring").textContent = byClass ? "colour by image" : "colour by class";
}
colouringLabel();
document.getElementById("colouring").addEventListener("click", () => {
  byClass = !byClass;
  colouringLabel();
  pointsAt = -1;  // fetched again in the other colours
  lastPointsFetch = 0;
});
// The classes' legend (a run with semantic labels): swatch, name, points; drawn again when the model changes.
function legend(classes) {
  const shown = JSON.stringify(classes);
  if (shown === legendShown || classes.length === 0) return;
  legendShown = shown;
  document.getElementById("classes").style.display = "block";
  const box = document.getElementById("legend");
  box.replaceChildren();
  for (const c of classes) {
    const row = document.createElement("div");
    const sw = document.createElement("span");
    sw.className = "swatch";
    sw.style.background = "rgb(" + c.colour.map(v => Math.round(255 * v)).join(",") + ")";
    row.appendChild(sw);
    row.appendChild(document.createTextNode(c.name + " (" + c.points + ")"));
    box.appendChild(row);
  }
}
function fit(positions) {
  const box = new THREE.Box3().setFromArray(positions);
  const centre = box.getCenter(new THREE.Vector3());
  const size = Math.max(0.5, box.getSize(new THREE.Vector3()).length());
  controls.target.copy(centre);
  camera.position.set(centre.x, centre.y - 0.8 * size, centre.z - 1.2 * size);
  controls.update();
  fitted = true;
}

function frustums(state) {
  const c = state.camera, d = 0.08;
  const corners = [[0, 0], [c.width, 0], [c.width, c.height], [0, c.height]].map(
    ([u, v]) => new THREE.Vector3((u - c.cx) / c.fx * d, (v - c.cy) / c.fy * d, d));
  const out = [];
  for (const kf of state.keyframe_poses) {
    const m = new THREE.Matrix4();
    m.set(...kf.T_w_c);
    const o = new THREE.Vector3(0, 0, 0).applyMatrix4(m);
    const w = corners.map(p => p.clone().applyMatrix4(m));
    for (let i = 0; i < 4; ++i) out.push(o, w[i], w[i], w[(i + 1) % 4]);
  }
  const a = new Float32Array(out.length * 3);
  out.forEach((p, i) => { a[3 * i] = p.x; a[3 * i + 1] = p.y; a[3 * i + 2] = p.z; });
  frustGeom.setAttribute("position", new THREE.BufferAttribute(a, 3));
}

async function fetchPoints() {
  pointsBusy = true;
  try {
    const r = await fetch(byClass ? "/api/points?colour=class" : "/api/points");
    const f = new Float32Array(await r.arrayBuffer());
    const n = f.length / 6, pos = new Float32Array(3 * n), col = new Float32Array(3 * n);
    for (let i = 0; i < n; ++i) for (let k = 0; k < 3; ++k) { pos[3 * i + k] = f[6 * i + k]; col[3 * i + k] = f[6 * i + 3 + k]; }
    pointGeom.setAttribute("position", new THREE.BufferAttribute(pos, 3));
    pointGeom.setAttribute("color", new THREE.BufferAttribute(col, 3));
  } finally { pointsBusy = false; }
}

async function poll() {
  try {
    const r = await fetch("/api/state");
    const s = await r.json();
    document.getElementById("status").textContent = s.status;
    document.getElementById("frames").textContent = s.frames;
    document.getElementById("kfs").textContent = s.keyframes;
    document.getElementById("lost").textContent = s.lost;
    document.getElementById("fps").textContent = s.fps.toFixed(1);
    document.getElementById("points").textContent = s.points;
    document.getElementById("model").textContent =
      s.model ? "(model of " + s.model.keyframes + " key-frames" + (s.model.final ? ")" : ", live)") : "";
    document.getElementById("tracking").textContent =
      s.current.index < 0 ? "" : "frame " + s.current.index + (s.current.tracked ? " tracked" : " lost" + (s.current.failure ? ": " + s.current.failure : ""));
    const pos = new Float32Array(3 * s.trajectory.length);
    s.trajectory.forEach((p, i) => { pos[3 * i] = p[0]; pos[3 * i + 1] = p[1]; pos[3 * i + 2] = p[2]; });
    trajGeom.setAttribute("position", new THREE.BufferAttribute(pos, 3));
    trajGeom.setDrawRange(0, s.trajectory.length);
    if (!fitted && s.trajectory.length >= 2) fit(pos);
    frustums(s);
    legend(s.classes || []);
    const now = performance.now();
    if (s.points_version !== pointsAt && !pointsBusy && now - lastPointsFetch > 1000) {
      pointsAt = s.points_version;
      lastPointsFetch = now;
      fetchPoints();
    }
    const img = document.getElementById("frame");
    if (s.frames > 0 && !s.status.startsWith("finished")) {
      img.style.display = "block";
      img.className = s.current.tracked ? "tracked" : "lost";
      img.src = "/api/frame.jpg?" + s.frames;
    }
  } catch (e) {
    document.getElementById("status").textContent = "disconnected";
  }
  setTimeout(poll, 300);
}

window.addEventListener("resize", () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
});
(function animate() { requestAnimationFrame(animate); controls.update(); renderer.render(scene, camera); })();
poll();
</script></body></html>
)HTML";
}

}  // namespace cnnslam::viewer
