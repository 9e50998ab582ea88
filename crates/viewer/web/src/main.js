// The page of `smcmr view`: the mesh in WebGL (three.js), coloured by part or by a field,
// with the controls that ask the server for step 2 (K, method, clean-up) or another
// feature's step 1. Every request carries the token of the page's own URL (`t`).
//
// Wire formats (see crates/viewer/src/app.rs):
//   /api/mesh     u32 n, u32 m, f32 positions[3n], u32 triangles[3m]
//   /api/segment  u32 L, L bytes of JSON (parts, legend, timings), zero padding to 4,
//                 u16 label per triangle
//   /api/field    f32 value per vertex
// `?flat=1` turns lighting and antialiasing off (one exact colour per part, for tests).
import {
  BufferAttribute,
  BufferGeometry,
  Color,
  DirectionalLight,
  HemisphereLight,
  Mesh,
  MeshBasicMaterial,
  MeshLambertMaterial,
  PerspectiveCamera,
  Scene,
  SRGBColorSpace,
  Vector3,
  WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

const query = new URLSearchParams(location.search);
const token = query.get('t') || '';
const flat = query.get('flat') === '1';

// What the page shows, for people (the status line) and for tests (window.smcmrState).
const state = {
  ready: false,
  busy: false,
  error: null,
  mesh: 0,
  feature: null,
  method: null,
  cleanup: null,
  k: null,
  parts: 0,
  legend: [],
  colour: 'parts',
  channel: 0,
  latencies: [],
  lastLatencyMs: null,
  serverMs: null,
};
window.smcmrState = state;

const $ = (id) => document.getElementById(id);

async function api(path, params) {
  const u = new URLSearchParams({ t: token, ...params });
  const r = await fetch(`${path}?${u}`, { cache: 'no-store' });
  if (!r.ok) {
    throw new Error(`${r.status}: ${(await r.text()).trim()}`);
  }
  return r;
}

function setStatus(text, isError = false) {
  const s = $('status');
  s.textContent = text;
  s.className = isError ? 'error' : '';
}

// ---- three.js scene -------------------------------------------------------------------

const container = $('view');
const renderer = new WebGLRenderer({ antialias: !flat, preserveDrawingBuffer: true });
renderer.setPixelRatio(flat ? 1 : window.devicePixelRatio);
renderer.setClearColor(new Color(0xffffff));
container.appendChild(renderer.domElement);
const scene = new Scene();
const camera = new PerspectiveCamera(35, 1, 0.01, 1000);
const controls = new OrbitControls(camera, renderer.domElement);
controls.addEventListener('change', render);
if (!flat) {
  scene.add(new HemisphereLight(0xffffff, 0x606060, 1.8));
  const sun = new DirectionalLight(0xffffff, 1.6);
  sun.position.set(1, 2, 3);
  camera.add(sun);
}
scene.add(camera);

let geometry = null; // non-indexed: 3 vertices per triangle, so parts are flat colours
let object = null;
let triangles = null; // Uint32Array, 3 per triangle (for per-vertex fields)
let labels = null; // Uint16Array, 1 per triangle

function render() {
  renderer.render(scene, camera);
}

function resize() {
  const w = container.clientWidth;
  const h = container.clientHeight;
  renderer.setSize(w, h);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
  render();
}
window.addEventListener('resize', resize);

function showMesh(buf) {
  const dv = new DataView(buf);
  const n = dv.getUint32(0, true);
  const m = dv.getUint32(4, true);
  const pos = new Float32Array(buf, 8, 3 * n);
  triangles = new Uint32Array(buf, 8 + 12 * n, 3 * m);
  const expanded = new Float32Array(9 * m);
  for (let c = 0; c < 3 * m; c++) {
    const v = triangles[c];
    expanded[3 * c] = pos[3 * v];
    expanded[3 * c + 1] = pos[3 * v + 1];
    expanded[3 * c + 2] = pos[3 * v + 2];
  }
  if (object) {
    scene.remove(object);
    geometry.dispose();
  }
  geometry = new BufferGeometry();
  geometry.setAttribute('position', new BufferAttribute(expanded, 3));
  geometry.setAttribute('color', new BufferAttribute(new Float32Array(9 * m).fill(0.8), 3));
  if (!flat) {
    geometry.computeVertexNormals();
  }
  const material = flat
    ? new MeshBasicMaterial({ vertexColors: true })
    : new MeshLambertMaterial({ vertexColors: true });
  object = new Mesh(geometry, material);
  scene.add(object);
  geometry.computeBoundingSphere();
  const { center, radius } = geometry.boundingSphere;
  controls.target.copy(center);
  const dist = radius / Math.sin((camera.fov * Math.PI) / 360);
  camera.position.copy(center).add(new Vector3(0.35, 0.25, 1).normalize().multiplyScalar(dist * 1.05));
  camera.near = dist / 100;
  camera.far = dist * 10;
  camera.updateProjectionMatrix();
  controls.update();
  resize();
}

// sRGB palette bytes -> the renderer's linear working colour space
function linear(rgb) {
  const c = new Color();
  c.setRGB(rgb[0] / 255, rgb[1] / 255, rgb[2] / 255, SRGBColorSpace);
  return c;
}

function colourParts(legend) {
  const lut = new Map(legend.map((e) => [e.label, linear(e.color)]));
  const grey = new Color(0.5, 0.5, 0.5);
  const col = geometry.getAttribute('color');
  const a = col.array;
  for (let t = 0; t < labels.length; t++) {
    const c = lut.get(labels[t]) || grey;
    for (let j = 0; j < 3; j++) {
      const o = 9 * t + 3 * j;
      a[o] = c.r;
      a[o + 1] = c.g;
      a[o + 2] = c.b;
    }
  }
  col.needsUpdate = true;
}

// viridis, 9 stops
const VIRIDIS = [
  [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
  [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37],
].map(linear);

function heat(x) {
  const s = Math.min(Math.max(x, 0), 1) * (VIRIDIS.length - 1);
  const i = Math.min(Math.floor(s), VIRIDIS.length - 2);
  return VIRIDIS[i].clone().lerp(VIRIDIS[i + 1], s - i);
}

function colourField(values) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const v of values) {
    if (v < lo) lo = v;
    if (v > hi) hi = v;
  }
  const span = hi > lo ? hi - lo : 1;
  const a = geometry.getAttribute('color').array;
  for (let c = 0; c < triangles.length; c++) {
    const h = heat((values[triangles[c]] - lo) / span);
    a[3 * c] = h.r;
    a[3 * c + 1] = h.g;
    a[3 * c + 2] = h.b;
  }
  geometry.getAttribute('color').needsUpdate = true;
  return [lo, hi];
}

// ---- controls -------------------------------------------------------------------------

let meta = null;
let channels = null; // per field name: channel count, for the current mesh and feature
let seq = 0; // the latest segment request; older answers are dropped

function params() {
  return {
    mesh: String(state.mesh),
    feature: state.feature,
    method: state.method,
    cleanup: state.cleanup,
    k: String(state.k),
  };
}

function updateDownloads() {
  for (const f of ['seg', 'ply', 'vtp']) {
    const u = new URLSearchParams({ t: token, ...params(), format: f });
    const a = $(`dl-${f}`);
    a.href = `/api/download?${u}`;
    a.download = `${meta.meshes[state.mesh].name}.k${state.k}.${f}`;
  }
}

function showLegend(json) {
  const rows = json.legend.map((e) => {
    const rgb = `rgb(${e.color.join(',')})`;
    return `<tr><td><span class="sw" style="background:${rgb}"></span></td><td>${e.label}</td>` +
      `<td>${e.faces}</td><td>${(100 * e.area).toFixed(1)} %</td></tr>`;
  });
  $('legend').innerHTML = `<tr><th></th><th>label</th><th>faces</th><th>area</th></tr>${rows.join('')}`;
}

async function segment(t0 = performance.now()) {
  const mine = ++seq;
  state.busy = true;
  updateDownloads();
  try {
    const r = await api('/api/segment', params());
    const buf = await r.arrayBuffer();
    if (mine !== seq) return;
    const L = new DataView(buf).getUint32(0, true);
    const json = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, L)));
    const off = 4 + L + ((4 - (L % 4)) % 4);
    labels = new Uint16Array(buf, off, triangles.length / 3);
    state.legend = json.legend;
    showLegend(json);
    if (state.colour === 'parts') {
      colourParts(json.legend);
      render();
      renderer.getContext().finish();
    }
    const ms = performance.now() - t0;
    state.parts = json.parts;
    state.serverMs = json.server_ms;
    state.lastLatencyMs = ms;
    state.latencies.push(ms);
    state.error = null;
    const warn = json.warnings.length ? ` — ${json.warnings.join('; ')}` : '';
    setStatus(`${json.parts} parts for K = ${state.k}: ${ms.toFixed(0)} ms ` +
      `(server ${json.server_ms.toFixed(1)} ms)${warn}`);
  } catch (e) {
    if (mine !== seq) return;
    state.error = String(e.message || e);
    setStatus(state.error, true);
  } finally {
    if (mine === seq) {
      state.busy = false;
      state.ready = true;
    }
  }
}

function fillSelect(sel, items, value) {
  sel.innerHTML = items.map((x) => `<option value="${x}">${x}</option>`).join('');
  sel.value = String(value);
}

function fillChannels() {
  const n = state.colour === 'parts' ? 0 : channels[state.colour] || 0;
  fillSelect($('channel'), [...Array(n).keys()], Math.min(state.channel, Math.max(n - 1, 0)));
  state.channel = Number($('channel').value) || 0;
  $('channel').disabled = n <= 1;
}

async function recolour() {
  if (state.colour === 'parts') {
    if (labels) {
      colourParts(state.legend);
      render();
    }
    $('legend').style.display = '';
    $('scale').style.display = 'none';
    return;
  }
  state.busy = true;
  try {
    const r = await api('/api/field', {
      mesh: String(state.mesh),
      feature: state.feature,
      field: state.colour,
      channel: String(state.channel),
    });
    const [lo, hi] = colourField(new Float32Array(await r.arrayBuffer()));
    render();
    $('legend').style.display = 'none';
    $('scale').style.display = '';
    $('scale-lo').textContent = lo.toPrecision(3);
    $('scale-hi').textContent = hi.toPrecision(3);
  } catch (e) {
    setStatus(String(e.message || e), true);
  } finally {
    state.busy = false;
  }
}

// step 1 for the current mesh and feature (computed once, then cached), then step 2
async function step1() {
  state.busy = true;
  setStatus(`${meta.meshes[state.mesh].name}: step 1 (${state.feature})…`);
  try {
    const r = await api('/api/step1', { mesh: String(state.mesh), feature: state.feature });
    channels = (await r.json()).channels;
  } catch (e) {
    state.error = String(e.message || e);
    setStatus(state.error, true);
    state.busy = false;
    return;
  }
  fillChannels();
  await segment();
  if (state.colour !== 'parts') await recolour();
}

function setFeature(f) {
  state.feature = f;
  state.method = meta.defaults[f].method;
  state.cleanup = meta.defaults[f].cleanup;
  $('feature').value = f;
  $('method').value = state.method;
  $('cleanup').value = state.cleanup;
}

async function loadMesh(i) {
  state.mesh = i;
  state.busy = true;
  setStatus(`loading ${meta.meshes[i].name}…`);
  const r = await api('/api/mesh', { mesh: String(i) });
  showMesh(await r.arrayBuffer());
  await step1();
}

async function main() {
  meta = await (await api('/api/meta', {})).json();
  fillSelect($('mesh'), [], 0);
  $('mesh').innerHTML = meta.meshes
    .map((m, i) => `<option value="${i}">${m.name} (${m.vertices} v, ${m.faces} f)</option>`)
    .join('');
  $('mesh').disabled = meta.meshes.length < 2;
  fillSelect($('feature'), meta.features, meta.feature);
  fillSelect($('method'), meta.methods, '');
  fillSelect($('cleanup'), meta.cleanups, '');
  fillSelect($('colour'), ['parts', ...meta.fields], 'parts');
  const k = $('k');
  k.min = 2;
  k.max = meta.kmax;
  k.value = meta.k;
  state.k = meta.k;
  $('k-value').textContent = meta.k;
  setFeature(meta.feature);

  k.addEventListener('input', () => {
    const t0 = performance.now();
    state.k = Number(k.value);
    $('k-value').textContent = k.value;
    segment(t0);
  });
  $('mesh').addEventListener('change', (e) => loadMesh(Number(e.target.value)));
  $('feature').addEventListener('change', (e) => {
    setFeature(e.target.value);
    step1();
  });
  $('method').addEventListener('change', (e) => {
    state.method = e.target.value;
    segment();
  });
  $('cleanup').addEventListener('change', (e) => {
    state.cleanup = e.target.value;
    segment();
  });
  $('colour').addEventListener('change', (e) => {
    state.colour = e.target.value;
    fillChannels();
    recolour();
  });
  $('channel').addEventListener('change', (e) => {
    state.channel = Number(e.target.value);
    recolour();
  });
  await loadMesh(0);
}

main().catch((e) => {
  state.error = String(e.message || e);
  setStatus(state.error, true);
});
