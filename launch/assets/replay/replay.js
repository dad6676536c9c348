// The replay page of a swarmhunt run (launch/src/replay). Runs as an inline module (the import
// map made in replay.html resolves 'three'), decodes the run's typed arrays and plays them back.
// Per frame it only writes into buffers made at load time, so long, large runs stay smooth.

import * as THREE from 'three';
import { OrbitControls } from 'three/OrbitControls';

const text = (id) => document.getElementById(id).textContent;
const DATA = JSON.parse(text('replay-data'));

function bytes(b64) {
  const s = atob(b64);
  const out = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
  return out;
}
const floats = (b64) => { const b = bytes(b64); return new Float32Array(b.buffer, 0, b.length >> 2); };

const times = floats(DATA.times);
const N = DATA.ticks;
const xyz = floats(DATA.xyz); // [agent][tick][3]
const status = bytes(DATA.status); // [agent][tick]
const az = floats(DATA.downwash_az); // [agent][tick]
const obsXyz = floats(DATA.obstacle_xyz); // [obstacle][obstacle tick][3]
const OT = DATA.obstacle_ticks;
const agents = DATA.agents;
const A = agents.length;
const t0 = times[0], tEnd = times[N - 1];
const targetIndex = agents.findIndex((a) => a.role === 'target');
const hunters = agents.filter((a) => a.role === 'hunter').length;
const STATUS = ['alive', 'failsafe', 'landed', 'crashed'];
const MARK_COLOURS = {
  kill: '#ff4d4d', lost: '#ffa64d', respawn: '#4dd2ff', collision: '#ff33cc', capture: '#4dff88',
  failsafe: '#ffd24d', gate: '#9a9aff', assignment: '#c0c0c0', hang: '#ff8080', exit: '#d09060',
  rejoin: '#80ffd0', landed: '#a0a0a0',
};

// --- scene ---------------------------------------------------------------------------------
THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
const view = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x10141a);
scene.add(new THREE.HemisphereLight(0xffffff, 0x303040, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(-8, -12, 20);
scene.add(sun);

const [bx0, by0, bz0] = DATA.bounds.min, [bx1, by1, bz1] = DATA.bounds.max;
const centre = new THREE.Vector3((bx0 + bx1) / 2, (by0 + by1) / 2, (bz0 + bz1) / 2);
const size = Math.max(bx1 - bx0, by1 - by0, bz1 - bz0);
const grid = new THREE.GridHelper(Math.max(bx1 - bx0, by1 - by0), Math.round(Math.max(bx1 - bx0, by1 - by0)), 0x3a4656, 0x262e38);
grid.rotation.x = Math.PI / 2;
grid.position.set(centre.x, centre.y, bz0);
scene.add(grid);
const box = new THREE.LineSegments(
  new THREE.EdgesGeometry(new THREE.BoxGeometry(bx1 - bx0, by1 - by0, bz1 - bz0)),
  new THREE.LineBasicMaterial({ color: 0x33404f }));
box.position.copy(centre);
scene.add(box);
scene.add(new THREE.AxesHelper(1.5));

const camera = new THREE.PerspectiveCamera(45, 1, 0.05, size * 20);
camera.position.set(centre.x + size * 0.9, centre.y - size * 1.1, centre.z + size * 0.75);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(centre.x, centre.y, Math.min(centre.z, bz0 + 5));
controls.enableDamping = true;
controls.update();

// --- agents, trails, downwash cylinders ----------------------------------------------------
function agentColour(i) {
  if (agents[i].role === 'target') return new THREE.Color(0xff2a2a);
  const k = agents.slice(0, i).filter((a) => a.role === 'hunter').length;
  return new THREE.Color().setHSL(0.08 + 0.8 * (k / Math.max(1, hunters)), 0.85, 0.58);
}
const bodyR = Math.max(DATA.body_radius, 0.12);
const bodyGeometry = new THREE.SphereGeometry(bodyR, 20, 14);
const colours = [], bodies = [], trails = [], cylinders = [];
const grey = new THREE.Color(0x777777), amber = new THREE.Color(0xffb020);
const cylGeometry = new THREE.CylinderGeometry(DATA.r_sens, DATA.r_sens, DATA.h_sens, 40, 1, true)
  .rotateX(Math.PI / 2).translate(0, 0, -DATA.h_sens / 2);
const cylRim = new THREE.EdgesGeometry(new THREE.CylinderGeometry(DATA.r_sens, DATA.r_sens, DATA.h_sens, 40, 1, false)
  .rotateX(Math.PI / 2).translate(0, 0, -DATA.h_sens / 2), 30);
for (let i = 0; i < A; i++) {
  const c = agentColour(i);
  colours.push(c);
  const body = new THREE.Mesh(bodyGeometry, new THREE.MeshStandardMaterial({ color: c.clone(), roughness: 0.5 }));
  body.userData.status = -1;
  scene.add(body);
  bodies.push(body);
  const g = new THREE.BufferGeometry();
  // The agent's whole path is one view into `xyz`; the frame only moves the draw range.
  g.setAttribute('position', new THREE.BufferAttribute(xyz.subarray(i * N * 3, (i + 1) * N * 3), 3));
  g.computeBoundingSphere();
  g.setDrawRange(0, 1);
  const line = new THREE.Line(g, new THREE.LineBasicMaterial({ color: c, transparent: true, opacity: 0.85 }));
  scene.add(line);
  trails.push(line);
  const cyl = new THREE.Group();
  const shell = new THREE.Mesh(cylGeometry, new THREE.MeshBasicMaterial({
    color: c, transparent: true, opacity: 0.1, side: THREE.DoubleSide, depthWrite: false }));
  const rim = new THREE.LineSegments(cylRim, new THREE.LineBasicMaterial({ color: c, transparent: true, opacity: 0.45 }));
  cyl.add(shell, rim);
  cyl.visible = false;
  scene.add(cyl);
  cylinders.push({ group: cyl, shell, occupied: false });
}

// --- obstacles -----------------------------------------------------------------------------
const obstacleMaterial = new THREE.MeshStandardMaterial({ color: 0x7f8ea3, roughness: 0.8, transparent: true, opacity: 0.82 });
const obstacles = DATA.obstacles.map((o) => {
  const geometry = o.kind === 'sphere'
    ? new THREE.SphereGeometry(o.radius, 24, 16)
    : new THREE.CylinderGeometry(o.radius, o.radius, o.height, 28).rotateX(Math.PI / 2).translate(0, 0, o.height / 2);
  const mesh = new THREE.Mesh(geometry, obstacleMaterial);
  scene.add(mesh);
  return mesh;
});

// --- formation -----------------------------------------------------------------------------
const maxV = Math.max(1, hunters);
const vertexBuf = new Float32Array(maxV * 3);
const vertexGeometry = new THREE.BufferGeometry();
vertexGeometry.setAttribute('position', new THREE.BufferAttribute(vertexBuf, 3));
const vertices = new THREE.Points(vertexGeometry, new THREE.PointsMaterial({ color: 0xffffff, size: 7, sizeAttenuation: false }));
vertices.frustumCulled = false;
const edgeBuf = new Float32Array(maxV * (maxV - 1) * 3 + 6);
const edgeGeometry = new THREE.BufferGeometry();
edgeGeometry.setAttribute('position', new THREE.BufferAttribute(edgeBuf, 3));
const edges = new THREE.LineSegments(edgeGeometry, new THREE.LineBasicMaterial({ color: 0xe8e8ff, transparent: true, opacity: 0.55 }));
edges.frustumCulled = false;
const linkBuf = new Float32Array(maxV * 6);
const linkGeometry = new THREE.BufferGeometry();
linkGeometry.setAttribute('position', new THREE.BufferAttribute(linkBuf, 3));
const links = new THREE.LineSegments(linkGeometry, new THREE.LineBasicMaterial({ color: 0x8899aa, transparent: true, opacity: 0.6 }));
links.frustumCulled = false;
const formation = new THREE.Group();
formation.add(vertices, edges, links);
scene.add(formation);
// Each epoch's polyhedron edges: the vertex pairs at (nearly) the shortest distance, which for
// the platonic solids are exactly their edges.
for (const e of DATA.epochs) {
  const o = e.offsets, n = e.live.length;
  let shortest = Infinity;
  const d = (a, b) => Math.hypot(o[3 * a] - o[3 * b], o[3 * a + 1] - o[3 * b + 1], o[3 * a + 2] - o[3 * b + 2]);
  for (let a = 0; a < n; a++) for (let b = a + 1; b < n; b++) shortest = Math.min(shortest, d(a, b));
  e.pairs = [];
  for (let a = 0; a < n; a++) for (let b = a + 1; b < n; b++) if (d(a, b) <= shortest * 1.2) e.pairs.push(a, b);
}

// --- state and one frame -------------------------------------------------------------------
const state = { t: t0, playing: false, speed: 4, trail: -1, tick: -1, epoch: -2, hover: -1, hoverTick: -1 };
const tmp = new THREE.Vector3();
const ndc = { x: 0, y: 0, px: 0, py: 0, inside: false };

function tickAt(t) { // last tick with time <= t
  let lo = 0, hi = N - 1;
  if (t <= times[0]) return 0;
  if (t >= times[hi]) return hi;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (times[mid] <= t) lo = mid; else hi = mid; }
  return lo;
}
function epochAt(t) {
  let k = -1;
  for (let i = 0; i < DATA.epochs.length; i++) if (DATA.epochs[i].t <= t) k = i;
  return k;
}
// Agent a's position at tick k plus fraction f toward tick k+1, into v.
function agentAt(a, k, f, v) {
  const i = (a * N + k) * 3, j = k + 1 < N ? i + 3 : i;
  return v.set(xyz[i] + (xyz[j] - xyz[i]) * f, xyz[i + 1] + (xyz[j + 1] - xyz[i + 1]) * f, xyz[i + 2] + (xyz[j + 2] - xyz[i + 2]) * f);
}

function update() {
  const k = tickAt(state.t);
  const f = k + 1 < N && times[k + 1] > times[k] ? Math.min(1, (state.t - times[k]) / (times[k + 1] - times[k])) : 0;
  for (let a = 0; a < A; a++) {
    const body = bodies[a];
    agentAt(a, k, f, body.position);
    const s = status[a * N + k];
    if (s !== body.userData.status) {
      body.userData.status = s;
      body.material.color.copy(s === 3 ? grey : s === 1 ? amber : colours[a]);
    }
    const trail = trails[a];
    trail.visible = state.trail !== 0;
    let first = 0;
    if (state.trail > 0) first = tickAt(state.t - state.trail);
    trail.geometry.setDrawRange(first, k - first + 1);
    cylinders[a].group.position.copy(body.position);
  }
  if (cylinders[0] && cylinders[0].group.visible) {
    // A cylinder lights up while another UAV is inside it (below its drone, within r_sens).
    for (let a = 0; a < A; a++) {
      const p = bodies[a].position;
      let occupied = false;
      for (let b = 0; b < A && !occupied; b++) {
        if (b === a) continue;
        const q = bodies[b].position, dz = p.z - q.z;
        occupied = dz > 0 && dz < DATA.h_sens && Math.hypot(p.x - q.x, p.y - q.y) < DATA.r_sens;
      }
      const c = cylinders[a];
      if (occupied !== c.occupied) {
        c.occupied = occupied;
        c.shell.material.opacity = occupied ? 0.32 : 0.1;
        c.shell.material.color.copy(occupied ? amber : colours[a]);
      }
    }
  }
  const ko = OT > 1 ? k : 0;
  for (let o = 0; o < obstacles.length; o++) {
    const i = (o * OT + ko) * 3;
    obstacles[o].position.set(obsXyz[i], obsXyz[i + 1], obsXyz[i + 2]);
  }
  updateFormation(k, f);
  if (k !== state.tick) {
    state.tick = k;
    scrub.value = String(k);
    clock.textContent = `t = ${times[k].toFixed(1)} s / ${tEnd.toFixed(1)} s`;
  }
}

function updateFormation(k, f) {
  const e = epochAt(state.t);
  if (e !== state.epoch) {
    state.epoch = e;
    const ep = DATA.epochs[e];
    vertexGeometry.setDrawRange(0, ep ? ep.live.length : 0);
    edgeGeometry.setDrawRange(0, ep ? ep.pairs.length : 0);
    linkGeometry.setDrawRange(0, ep ? ep.live.length * 2 : 0);
    epochLabel.textContent = ep ? `formation: ${ep.shape}, epoch ${ep.epoch}, ${ep.live.length} live` : 'formation: none yet';
  }
  if (e < 0 || targetIndex < 0 || !formation.visible) return;
  const ep = DATA.epochs[e], o = ep.offsets;
  agentAt(targetIndex, k, f, tmp);
  for (let v = 0; v < ep.live.length; v++) {
    vertexBuf[3 * v] = tmp.x + o[3 * v];
    vertexBuf[3 * v + 1] = tmp.y + o[3 * v + 1];
    vertexBuf[3 * v + 2] = Math.max(DATA.floor, tmp.z + o[3 * v + 2]);
    const h = bodies[ep.live[v]].position;
    linkBuf[6 * v] = h.x; linkBuf[6 * v + 1] = h.y; linkBuf[6 * v + 2] = h.z;
    linkBuf[6 * v + 3] = vertexBuf[3 * v]; linkBuf[6 * v + 4] = vertexBuf[3 * v + 1]; linkBuf[6 * v + 5] = vertexBuf[3 * v + 2];
  }
  for (let p = 0; p < ep.pairs.length; p++) {
    const v = ep.pairs[p];
    edgeBuf[3 * p] = vertexBuf[3 * v]; edgeBuf[3 * p + 1] = vertexBuf[3 * v + 1]; edgeBuf[3 * p + 2] = vertexBuf[3 * v + 2];
  }
  vertexGeometry.attributes.position.needsUpdate = true;
  edgeGeometry.attributes.position.needsUpdate = true;
  linkGeometry.attributes.position.needsUpdate = true;
}

// The agent nearest the pointer on screen (within 14 px) is named.
function updateHover() {
  if (!ndc.inside) { if (state.hover !== -1) { state.hover = -1; hover.style.display = 'none'; } return; }
  const w = renderer.domElement.clientWidth, h = renderer.domElement.clientHeight;
  let best = -1, bestD = 14 * 14;
  for (let a = 0; a < A; a++) {
    tmp.copy(bodies[a].position).project(camera);
    if (tmp.z > 1) continue;
    const dx = (tmp.x - ndc.x) * w / 2, dy = (tmp.y - ndc.y) * h / 2, d = dx * dx + dy * dy;
    if (d < bestD) { bestD = d; best = a; }
  }
  if (best !== state.hover || (best >= 0 && state.tick !== state.hoverTick)) {
    state.hover = best;
    state.hoverTick = state.tick;
    if (best < 0) { hover.style.display = 'none'; return; }
    const p = bodies[best].position, k = best * N + state.tick;
    hover.textContent = `${agents[best].id} (${agents[best].role}) · ${STATUS[status[k]]} · ` +
      `(${p.x.toFixed(2)}, ${p.y.toFixed(2)}, ${p.z.toFixed(2)}) m · downwash ${az[k].toFixed(2)} m/s²`;
    hover.style.display = 'block';
  }
  if (best >= 0) { hover.style.left = `${ndc.px + 14}px`; hover.style.top = `${ndc.py + 10}px`; }
}

function render() {
  controls.update();
  renderer.render(scene, camera);
}

// --- UI ------------------------------------------------------------------------------------
const $ = (id) => document.getElementById(id);
const clock = $('clock'), scrub = $('scrub'), play = $('play'), hover = $('hover'), marksCanvas = $('marks');
const epochLabel = document.createElement('div');
$('sub').append(epochLabel);
$('title').textContent = `${DATA.name} · seed ${DATA.seed} · ${hunters} hunters · ${DATA.obstacles.length} obstacles`;
const note = document.createElement('div');
note.textContent = OT > 1 ? '' : 'obstacles: where scenario.toml puts them (this run folder has no obstacles.csv)';
$('sub').append(note);
scrub.max = String(N - 1);

function setPlaying(p) {
  state.playing = p;
  if (p && state.t >= tEnd) state.t = t0;
  play.textContent = p ? '❚❚ pause' : '▶ play';
}
function seek(t) { state.t = Math.min(tEnd, Math.max(t0, t)); }
play.onclick = () => setPlaying(!state.playing);
scrub.oninput = () => { seek(times[Number(scrub.value)]); };
$('speed').onchange = (e) => { state.speed = Number(e.target.value); };
$('trail').onchange = (e) => { state.trail = Number(e.target.value); };
$('downwash').onchange = (e) => { for (const c of cylinders) c.group.visible = e.target.checked; };
$('formation').onchange = (e) => { formation.visible = e.target.checked; };
window.addEventListener('keydown', (e) => {
  if (e.target.tagName === 'SELECT') return;
  if (e.key === ' ') { setPlaying(!state.playing); e.preventDefault(); }
  else if (e.key === 'ArrowRight') seek(times[Math.min(N - 1, state.tick + 1)]);
  else if (e.key === 'ArrowLeft') seek(times[Math.max(0, state.tick - 1)]);
  else if (e.key === 'Home') seek(t0);
  else if (e.key === 'End') seek(tEnd);
});
renderer.domElement.addEventListener('pointermove', (e) => {
  const r = renderer.domElement.getBoundingClientRect();
  ndc.px = e.clientX; ndc.py = e.clientY;
  ndc.x = ((e.clientX - r.left) / r.width) * 2 - 1;
  ndc.y = -((e.clientY - r.top) / r.height) * 2 + 1;
  ndc.inside = true;
});
renderer.domElement.addEventListener('pointerleave', () => { ndc.inside = false; });

// Events on the timeline: a coloured tick per event; hover names it, a click jumps to it.
const legend = {};
for (const [, kind] of DATA.marks) legend[kind] = (legend[kind] || 0) + 1;
$('legend').innerHTML = Object.entries(legend)
  .map(([k, n]) => `<span><i style="background:${MARK_COLOURS[k] || '#fff'}"></i>${k} ${n}</span>`).join('');
// The range input's thumb travels between half-thumb insets; the marks use the same span.
const THUMB = 8;
function markX(t, w) { return THUMB + ((t - t0) / Math.max(1e-9, tEnd - t0)) * (w - 2 * THUMB); }
function drawMarks() {
  const w = marksCanvas.clientWidth, h = marksCanvas.clientHeight, dpr = window.devicePixelRatio || 1;
  marksCanvas.width = Math.round(w * dpr); marksCanvas.height = Math.round(h * dpr);
  const g = marksCanvas.getContext('2d');
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.fillStyle = '#232a35'; g.fillRect(0, 0, w, h);
  for (const [t, kind] of DATA.marks) {
    g.fillStyle = MARK_COLOURS[kind] || '#fff';
    const big = kind !== 'gate' && kind !== 'assignment';
    g.fillRect(Math.round(markX(t, w)) - 1, big ? 0 : h / 2, big ? 3 : 2, big ? h : h / 2);
  }
}
function markNear(clientX) {
  const r = marksCanvas.getBoundingClientRect();
  let best = -1, bestD = 6;
  DATA.marks.forEach((m, i) => {
    const d = Math.abs(markX(m[0], r.width) - (clientX - r.left));
    if (d < bestD) { bestD = d; best = i; }
  });
  return best;
}
marksCanvas.addEventListener('mousemove', (e) => {
  const i = markNear(e.clientX);
  marksCanvas.title = i < 0 ? '' : DATA.marks.filter((m) => Math.abs(m[0] - DATA.marks[i][0]) < 0.05)
    .map((m) => `${m[0].toFixed(1)} s: ${m[3]}`).join('\n');
});
marksCanvas.addEventListener('click', (e) => {
  const i = markNear(e.clientX);
  if (i >= 0) seek(DATA.marks[i][0]);
  else { const r = marksCanvas.getBoundingClientRect(); seek(t0 + ((e.clientX - r.left - THUMB) / (r.width - 2 * THUMB)) * (tEnd - t0)); }
});

function resize() {
  const w = view.clientWidth, h = view.clientHeight;
  renderer.setSize(w, h);
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
  drawMarks();
}
window.addEventListener('resize', resize);
resize();

let last = performance.now();
function frame(now) {
  const dt = Math.min(0.1, (now - last) / 1000);
  last = now;
  if (state.playing) {
    state.t += dt * state.speed;
    if (state.t >= tEnd) { state.t = tEnd; setPlaying(false); }
  }
  update();
  updateHover();
  render();
  requestAnimationFrame(frame);
}

// --- self-test (replay.html#selftest) ------------------------------------------------------
// Steps the timeline itself, records where the agents and obstacles are at the start and the
// end, times each frame and writes a JSON verdict into #selftest for a headless browser.
function selftest() {
  const snapshot = (meshes) => meshes.map((m) => m.position.toArray());
  const moved = (a, b) => a.reduce((mx, p, i) => Math.max(mx, Math.hypot(p[0] - b[i][0], p[1] - b[i][1], p[2] - b[i][2])), 0);
  seek(t0); update(); render();
  const agents0 = snapshot(bodies), obstacles0 = snapshot(obstacles);
  for (const c of cylinders) c.group.visible = true;
  $('downwash').checked = true;
  // The first frame compiles the shaders: timed on its own.
  let begin = performance.now();
  seek(t0 + (tEnd - t0) * 0.5); update(); render();
  const firstMs = performance.now() - begin;
  // Each frame timed whole (update and render) and its update alone: under a software GL
  // (SwiftShader in CI) rendering dominates, the page's own work per frame is the update.
  const frames = 200, ms = [], updateMs = [];
  for (let i = 0; i <= frames; i++) {
    const start = performance.now();
    seek(t0 + (tEnd - t0) * (i / frames));
    update();
    updateMs.push(performance.now() - start);
    render();
    ms.push(performance.now() - start);
  }
  const agents1 = snapshot(bodies), obstacles1 = snapshot(obstacles);
  // Point at hunter 0 on screen: the hover label must name it.
  tmp.copy(bodies[0].position).project(camera);
  Object.assign(ndc, { x: tmp.x, y: tmp.y, inside: true });
  updateHover();
  const hovered = hover.style.display === 'block' ? hover.textContent : '';
  Object.assign(ndc, { inside: false });
  updateHover();
  const gl = renderer.getContext();
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  // Read the picture back: a rendered scene has many colours, a dead canvas one.
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight, px = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
  const colours = new Set();
  for (let i = 0; i < px.length; i += 4 * 97) colours.add((px[i] << 16) | (px[i + 1] << 8) | px[i + 2]);
  const stats = (v) => {
    v.sort((a, b) => a - b);
    return { mean: v.reduce((s, x) => s + x, 0) / v.length, p95: v[Math.floor(v.length * 0.95)], max: v[v.length - 1] };
  };
  const verdict = {
    webgl: gl instanceof WebGL2RenderingContext ? 'webgl2' : (gl ? 'webgl' : null),
    gl_renderer: info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER),
    canvas: [w, h],
    distinct_colours: colours.size,
    agents: A, hunters, ticks: N, obstacles: obstacles.length, obstacles_per_tick: OT > 1,
    marks: DATA.marks.length, mark_kinds: legend, epochs: DATA.epochs.length,
    agents_moved_m: moved(agents0, agents1), obstacles_moved_m: moved(obstacles0, obstacles1),
    hover: hovered,
    frames: ms.length, first_frame_ms: firstMs,
    frame_ms: stats(ms), update_ms: stats(updateMs),
    errors: window.replayErrors,
  };
  // Leave a picture worth a screenshot: late in the run, downwash cylinders and formation on.
  seek(t0 + (tEnd - t0) * 0.8); update(); render();
  $('selftest').textContent = JSON.stringify(verdict);
  document.title = 'selftest done';
}

if (location.hash === '#selftest') {
  try { selftest(); } catch (e) {
    window.replayErrors.push('selftest: ' + (e.stack || e));
    $('selftest').textContent = JSON.stringify({ errors: window.replayErrors });
  }
}
requestAnimationFrame(frame);
