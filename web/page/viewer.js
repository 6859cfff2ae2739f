// The mocast web viewer: ?src=URL of a .mocast file (any web server with byte ranges).
// Optional: &target=KG %, &cap=Mbit/s, &k1=, &k2=, &color=shaded|segment|class,
// &frame=f (pause at frame f), &aa=on|off (multisampling; default: off on a software
// rasteriser, on with a GPU), &ref=URL of the original as a .pc2 (the page then also shows
// the true KG of every prefix). The coarse animation plays as soon as the base packet is
// decoded and is refined in place as chunks arrive; playback never restarts.
//
// For scripts and tests, window.mocastViewer exposes the state ("loading", "base shown",
// "complete", "stopped", "error"; also body[data-state]), one log entry per payload, the GLB
// export, and a few hooks (see the end of this file).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { RangeStream, Decoder, StreamError, sessionOptions } from './stream.js';

const params = new URLSearchParams(location.search);
const $ = (id) => document.getElementById(id);
const sleepMs = (ms) => new Promise((r) => setTimeout(r, ms));

// Set when the picture changed (frame, positions, colours, camera, size): the animation loop
// renders only then, not every animation frame (SwiftShader's frames cost a core).
let needsRender = true;
function render() {
  renderer.render(scene, camera);
  needsRender = false;
}

const state = {
  phase: 'loading',
  log: [],            // per payload: chunk, bytes, bpvf, kgReported, kgTrue, ms (since page start)
  error: null,
  firstFrameMs: null,  // the base's first frame drawn (page clock, ms since navigation)
  firstFrame: null,    // which frame that was (reconstructed alone, before the others)
  frameReconstructedMs: null,  // ... when that frame's reconstruction was done
  frameReconstructionMs: null,  // how long it took (with the GFT basis rebuild, most of it)
  allFramesMs: null,   // ... when the base's whole animation was reconstructed after it
  firstFrameGpuMs: null,  // ... when the GPU had drawn it (a fence; seen at most this late)
  completeMs: null,
  // Page clock at: this script (and so three.js) loaded, decoder loaded, base packet's range
  // requested, its response arriving, its bytes taken by the decoder, decoder open on it.
  viewerMs: performance.now(),  // (before it waits for the base packet's request)
  moduleMs: null,
  baseRequestMs: null,
  baseResponseMs: null,
  baseInMs: null,
  openMs: null,
};

function setPhase(phase, text) {
  state.phase = phase;
  document.body.dataset.state = phase;
  $('status').textContent = text || phase;
  // For scripts that watch the page from outside without running code in it (the benchmark).
  if (['base shown', 'stopped', 'complete'].includes(phase)) console.debug(`mocast: ${phase}`);
}

function showError(message) {
  state.error = message;
  $('error').textContent = message;
  $('error').hidden = false;
  setPhase('error', 'error');
  console.error('mocast: ' + message);
}

// ---------------------------------------------------------------------------------------------
// Scene
// ---------------------------------------------------------------------------------------------

// The renderer's set-up and shader compilation hold this thread for a while: the base packet's
// request (index.html's first script, once the header is in) goes out first, unless the
// header takes longer than 50 ms.
if (globalThis.mocastPrefetch) await Promise.race([globalThis.mocastPrefetch.base, sleepMs(50)]);

// The drawing context. A software rasteriser (SwiftShader, as in headless Chromium, or llvmpipe)
// gets no multisampling: there 4x MSAA made each frame cost 3-4 times as much and held the first
// picture back by 100-300 ms on the GPU process after render() returned. A GPU gets it (on a
// fresh canvas: a canvas keeps the attributes of its first context).
// &aa=on|off overrides the choice.
function createContext() {
  const attributes = { alpha: true, depth: true, stencil: false, premultipliedAlpha: true, preserveDrawingBuffer: true };
  const probe = $('view');
  const gl = probe.getContext('webgl2', { ...attributes, antialias: false });
  if (!gl) return { canvas: probe, context: undefined };  // three.js reports it
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  const software = /swiftshader|llvmpipe|softpipe|software/i.test(name);
  if (params.get('aa') === 'off' || (software && params.get('aa') !== 'on')) return { canvas: probe, context: gl };
  const fresh = probe.cloneNode(false);
  probe.replaceWith(fresh);
  return { canvas: fresh, context: fresh.getContext('webgl2', { ...attributes, antialias: true }) || undefined };
}
const { canvas, context } = createContext();
const renderer = new THREE.WebGLRenderer({ canvas, context, preserveDrawingBuffer: true });
state.antialias = renderer.getContext().getContextAttributes().antialias;
// The material is fixed and its shaders are three.js's own: their info logs are not read back at
// the first draw (each a synchronous round trip to the GPU process).
renderer.debug.checkShaderErrors = false;
renderer.setPixelRatio(1);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x202428);
const camera = new THREE.PerspectiveCamera(35, 1, 0.01, 1000);
const controls = new OrbitControls(camera, canvas);
controls.addEventListener('change', () => { needsRender = true; });
// Sized now, before the shaders are sent off: resized later, the drawing buffer would be
// reallocated in the first animation frame, which waits for the GPU process's compile.
resize();
scene.add(new THREE.HemisphereLight(0xffffff, 0x444455, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.8);
sun.position.set(1, 2, 1.5);
scene.add(sun);
const material = new THREE.MeshStandardMaterial({ color: 0xc8c0b4, roughness: 0.7, metalness: 0.0,
                                                  side: THREE.DoubleSide });
let mesh = null;
// The material's shaders compile while the base packet is on its way, not at the first frame:
// with the scene's lights, which are part of the program.
{
  const warm = new THREE.Mesh(new THREE.BufferGeometry().setAttribute('position',
    new THREE.BufferAttribute(new Float32Array(9), 3)), material);
  scene.add(warm);
  renderer.compile(scene, camera);
  scene.remove(warm);
}

const anim = {
  numVertices: 0, numFrames: 0, frameRate: 30, positions: null, triangles: null,
  frame: 0, shownFrame: -1, shownVersion: -1, version: 0, time: 0, paused: false,
  colorMode: params.get('color') || 'shaded', colors: null, shownCluster: -1, up: 'y',
  onlyFrame: null,  // the frame anim.positions holds alone (the first picture), or null: all
};

function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== w || canvas.height !== h) {
    needsRender = true;
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(1, h);
    // The panel covers the left 250 pixels: the picture's centre moves right by half of that.
    camera.setViewOffset(w, h, w > 500 ? -125 : 0, 0, w, h);
    camera.updateProjectionMatrix();
  }
}

// The up axis, by mocast-view's rule (client/viewer/camera.cpp up_axis_of_mesh, ported): Y
// (OBJ, glTF, most tools) unless the first frame is mirror-symmetric across Y, i.e. Y is its
// left-right axis, as in Quake's Z-up MD2 and MD3 models; then Z. Symmetry: of the two axes
// other than the longest extent, the one whose mirror image through the centroid best overlaps
// the vertices' occupancy of a 24-cell grid (intersection over union, at least 0.3).
function upAxisOfMesh(p, n) {
  if (n < 2) return 'y';
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity], mean = [0, 0, 0];
  for (let v = 0; v < n; ++v) {
    for (let a = 0; a < 3; ++a) {
      const x = p[v * 3 + a];
      lo[a] = Math.min(lo[a], x);
      hi[a] = Math.max(hi[a], x);
      mean[a] += x / n;
    }
  }
  let longest = 0;
  for (let a = 1; a < 3; ++a) if (hi[a] - lo[a] > hi[longest] - lo[longest]) longest = a;
  const cell = (hi[longest] - lo[longest]) / 24;
  if (!(cell > 0) || !Number.isFinite(cell)) return 'y';
  const dims = [0, 1, 2].map((a) => Math.floor((hi[a] - lo[a]) / cell) + 1);
  const index = (x, y, z) => {
    let i = 0;
    const q = [x, y, z];
    for (let a = 0; a < 3; ++a) {
      const c = Math.floor((q[a] - lo[a]) / cell);
      if (c < 0 || c >= dims[a]) return -1;
      i = i * dims[a] + c;
    }
    return i;
  };
  const cells = dims[0] * dims[1] * dims[2];
  const occupied = new Uint8Array(cells);
  for (let v = 0; v < n; ++v) occupied[index(p[v * 3], p[v * 3 + 1], p[v * 3 + 2])] = 1;
  let count = 0;
  for (let c = 0; c < cells; ++c) count += occupied[c];
  let symmetric = -1, best = -1;
  for (let a = 0; a < 3; ++a) {
    if (a === longest) continue;
    const mirrored = new Uint8Array(cells);
    let outside = 0;
    for (let v = 0; v < n; ++v) {
      const m = [p[v * 3], p[v * 3 + 1], p[v * 3 + 2]];
      m[a] = 2 * mean[a] - m[a];
      const i = index(m[0], m[1], m[2]);
      if (i < 0) ++outside; else mirrored[i] = 1;
    }
    let both = 0, mirrorCount = 0;
    for (let c = 0; c < cells; ++c) { both += occupied[c] & mirrored[c]; mirrorCount += mirrored[c]; }
    const overlap = both / (count + mirrorCount + outside - both);
    if (overlap > best) { best = overlap; symmetric = a; }
  }
  return symmetric === 1 && best >= 0.3 ? 'z' : 'y';
}

// Builds the mesh from the first frame reconstructed and frames the camera on the box of the
// whole animation that the stream declares (box: min x, y, z, max x, y, z). The up axis comes
// from frame 0's positions (frame0; rec's own when it starts with frame 0).
function buildMesh(rec, triangles, box, frame0 = rec.positions) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(rec.numVertices * 3), 3));
  geometry.setAttribute('normal', new THREE.BufferAttribute(new Float32Array(rec.numVertices * 3), 3));
  geometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(rec.numVertices * 3).fill(1), 3));
  geometry.setIndex(new THREE.BufferAttribute(triangles, 1));
  mesh = new THREE.Mesh(geometry, material);
  anim.up = upAxisOfMesh(frame0, rec.numVertices);
  if (anim.up === 'z') mesh.rotation.x = -Math.PI / 2;
  mesh.frustumCulled = false;
  scene.add(mesh);
  mesh.updateMatrixWorld();
  const world = new THREE.Box3(new THREE.Vector3(...box.slice(0, 3)), new THREE.Vector3(...box.slice(3)))
    .applyMatrix4(mesh.matrixWorld);
  const center = world.getCenter(new THREE.Vector3());
  const size = world.getSize(new THREE.Vector3()).length();
  controls.target.copy(center);
  camera.position.copy(center).add(new THREE.Vector3(0.55, 0.35, 1.0).normalize().multiplyScalar(size * 1.5));
  camera.near = size / 100;
  camera.far = size * 20;
  camera.updateProjectionMatrix();
  controls.update();
  needsRender = true;
}

function updateColors() {
  if (!mesh) return;
  const useColors = anim.colorMode !== 'shaded' && anim.colors;
  if (material.vertexColors !== Boolean(useColors)) {
    material.vertexColors = Boolean(useColors);
    material.color.set(useColors ? 0xffffff : 0xc8c0b4);
    material.needsUpdate = true;
  }
  anim.shownCluster = -1;
  needsRender = true;
}

// Area-weighted vertex normals, as BufferGeometry.computeVertexNormals() gives them, in one
// typed loop: three.js's goes through an accessor per vertex, several times slower, and this
// runs for every frame shown (the first one on the way to the first picture).
function computeNormals(p, triangles, out) {
  out.fill(0);
  for (let t = 0; t < triangles.length; t += 3) {
    const a = triangles[t] * 3, b = triangles[t + 1] * 3, c = triangles[t + 2] * 3;
    const cbx = p[c] - p[b], cby = p[c + 1] - p[b + 1], cbz = p[c + 2] - p[b + 2];
    const abx = p[a] - p[b], aby = p[a + 1] - p[b + 1], abz = p[a + 2] - p[b + 2];
    const nx = cby * abz - cbz * aby, ny = cbz * abx - cbx * abz, nz = cbx * aby - cby * abx;
    for (const v of [a, b, c]) {
      out[v] += nx;
      out[v + 1] += ny;
      out[v + 2] += nz;
    }
  }
  for (let i = 0; i < out.length; i += 3) {
    const l = Math.hypot(out[i], out[i + 1], out[i + 2]) || 1;
    out[i] /= l;
    out[i + 1] /= l;
    out[i + 2] /= l;
  }
}

function drawFrame() {
  if (!mesh || !anim.positions) return;
  // Until the whole animation is in, anim.positions holds the one frame reconstructed first.
  const only = anim.onlyFrame !== null;
  const f = only ? anim.onlyFrame : anim.frame;
  if (f !== anim.shownFrame || anim.version !== anim.shownVersion) {
    const n3 = anim.numVertices * 3;
    const pos = mesh.geometry.attributes.position;
    pos.array.set(only ? anim.positions : anim.positions.subarray(f * n3, (f + 1) * n3));
    pos.needsUpdate = true;
    const normal = mesh.geometry.attributes.normal;
    computeNormals(pos.array, anim.triangles, normal.array);
    normal.needsUpdate = true;
    anim.shownFrame = f;
    anim.shownVersion = anim.version;
    needsRender = true;
  }
  if (anim.colorMode !== 'shaded' && anim.colors && anim.session) {
    const cluster = anim.session.clusterOfFrame(f);
    if (cluster !== anim.shownCluster) {
      const n3 = anim.numVertices * 3;
      const col = mesh.geometry.attributes.color;
      col.array.set(anim.colors.rgb.subarray(cluster * n3, (cluster + 1) * n3));
      col.needsUpdate = true;
      anim.shownCluster = cluster;
      needsRender = true;
    }
  }
  setText('s-frame', `${f + 1} / ${anim.numFrames}${anim.paused ? ' (paused)' : ''}`);
  setText('s-up', `+${anim.up.toUpperCase()}`);
}

// Writes an element's text only when it changes (drawFrame runs every animation frame).
function setText(id, text) {
  const e = $(id);
  if (e.textContent !== text) e.textContent = text;
}

let last = performance.now();
function tick(t) {
  const dt = (t - last) / 1000;
  last = t;
  resize();
  if (anim.numFrames > 0 && !anim.paused && anim.onlyFrame === null) {
    anim.time += dt;
    anim.frame = Math.floor(anim.time * anim.frameRate) % anim.numFrames;
  }
  drawFrame();
  controls.update();
  // Nothing is drawn before the mesh: the page's background is the scene's colour, and
  // SwiftShader's frames cost the CPU the decoder needs.
  if (mesh && needsRender) {
    render();
  }
  requestAnimationFrame(tick);
}
requestAnimationFrame(tick);

// ---------------------------------------------------------------------------------------------
// Panel
// ---------------------------------------------------------------------------------------------

function fmtBytes(b) { return b >= 1e6 ? `${(b / 1e6).toFixed(2)} MB` : `${(b / 1e3).toFixed(1)} kB`; }

function updatePanel(stream) {
  const dec = stream.dec;
  const received = dec.chunksReceived;
  $('s-bytes').textContent = fmtBytes(stream.bytes);
  if (anim.numFrames > 0) $('s-bpvf').textContent = (stream.bytes * 8 / (anim.numVertices * anim.numFrames)).toFixed(3);
  const kg = dec.kgReported(received - 1);
  $('s-kg').textContent = kg >= 0 ? `${kg.toFixed(3)} %${stream.skipping() ? ' (lower bound)' : ''}` : '-';
  $('s-chunks').textContent = `${received} of ${dec.chunkCount}`;
  const bw = stream.busySeconds > 0 ? stream.busyBytes * 8 / stream.busySeconds / 1e6 : 0;
  $('s-bw').textContent = `${bw.toFixed(2)} Mbit/s${stream.capBitsPerS > 0 ? ` (cap ${(stream.capBitsPerS / 1e6).toFixed(2)})` : ''}`;
  const last = state.log[state.log.length - 1];
  if (last && last.kgTrue !== null) {
    $('row-kg-true').hidden = false;
    $('s-kg-true').textContent = `${last.kgTrue.toFixed(3)} %`;
  }
}

// ---------------------------------------------------------------------------------------------
// Streaming
// ---------------------------------------------------------------------------------------------

let mod = null;
let stream = null;
let original = null;  // Float32Array of the original's positions (from ?ref=), or null

async function readPc2(url) {
  const resp = await fetch(url);
  if (!resp.ok) throw new StreamError(`HTTP ${resp.status} for ${url}`);
  const b = await resp.arrayBuffer();
  const v = new DataView(b);
  const n = v.getInt32(16, true), f = v.getInt32(28, true);
  if (b.byteLength !== 32 + n * f * 12) throw new StreamError(`${url} is not a PC2 point cache`);
  return new Float32Array(b.slice(32));
}

// The first picture of the page: the shown frame reconstructed alone and drawn before the rest
// of the base's animation is synthesised (onPayload(0) does that next).
function showFirstFrame(s) {
  const dec = s.dec;
  Object.assign(anim, { numVertices: dec.numVertices, numFrames: dec.numFrames, frameRate: dec.frameRate });
  anim.frame = Math.min(Math.max(0, anim.frame), anim.numFrames - 1);
  const t0 = performance.now();
  const first = dec.reconstructFrame(anim.frame);
  state.frameReconstructedMs = performance.now();
  state.frameReconstructionMs = state.frameReconstructedMs - t0;
  anim.triangles = dec.triangles();
  // (mocast-view's up-axis rule looks at frame 0: reconstructed too when another is shown.)
  buildMesh(first, anim.triangles, dec.box(), anim.frame === 0 ? first.positions : dec.reconstructFrame(0).positions);
  anim.positions = first.positions;
  anim.onlyFrame = anim.frame;
  anim.session = dec;
  anim.version++;
  refreshColors();
  drawFrame();
  render();
  state.firstFrameMs = performance.now();
  state.firstFrame = anim.frame;
  watchGpu((ms) => { state.firstFrameGpuMs = ms; });
  firstFramePositions = first.positions;
}
let firstFramePositions = null;

// Calls done(page clock) once the GPU has executed the commands issued so far (a WebGL2 fence,
// polled without blocking: render() returns when the commands are queued, and SwiftShader
// takes a while after that). The poll runs only when this thread is free, so the time is an
// upper bound.
function watchGpu(done) {
  const gl = renderer.getContext();
  const sync = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
  gl.flush();
  const poll = () => {
    if (gl.getSyncParameter(sync, gl.SYNC_STATUS) === gl.SIGNALED) {
      gl.deleteSync(sync);
      done(performance.now());
    } else {
      setTimeout(poll, 2);
    }
  };
  poll();
}

// Resolves once the browser has had the chance to present what was drawn (the next animation
// frame's task has run); in a hidden tab, which has no animation frames, after 50 ms.
const afterPresent = () => new Promise((resolve) => {
  const t = setTimeout(resolve, 50);
  requestAnimationFrame(() => setTimeout(() => { clearTimeout(t); resolve(); }, 0));
});

function onPayload(c) {
  const rec = stream.dec.reconstruct();
  if (c === 0) {
    Object.assign(anim, { numVertices: rec.numVertices, numFrames: rec.numFrames, frameRate: rec.frameRate });
    anim.triangles = stream.dec.triangles();
    if (!mesh) buildMesh(rec, anim.triangles, stream.dec.box());
  }
  anim.positions = rec.positions;
  anim.onlyFrame = null;
  anim.session = stream.dec;
  anim.version++;
  if (c === 0 || anim.colorMode !== 'shaded') refreshColors();
  const kgTrue = original ? stream.dec.kgAgainst(original) : null;
  state.log.push({ chunk: c, bytes: stream.bytes, wireBytes: stream.wireBytes, kgReported: stream.dec.kgReported(c),
                   kgTrue, ms: performance.now(), k1: stream.k1, k2: stream.k2 });
  if (c === 0) {
    drawFrame();
    render();
    state.allFramesMs = performance.now();
    if (state.firstFrame === null) state.firstFrameMs = state.allFramesMs;
    setPhase('base shown');
  } else {
    setPhase('refining', `refining: chunk ${c} of ${stream.dec.chunkCount - 1}`);
  }
  updatePanel(stream);
}

function refreshColors() {
  if (!stream || anim.colorMode === 'shaded') { anim.colors = null; updateColors(); return; }
  anim.colors = stream.dec.colors(anim.colorMode);
  updateColors();
}

function onEnd(reason) {
  updatePanel(stream);
  if (reason === 'complete') {
    state.completeMs = performance.now();
    setPhase('complete');
  } else {
    setPhase('stopped', reason.replace(/_/g, ' '));
  }
}

function settings() { return sessionOptions((name) => $(`c-${name}`).value); }

// booted: boot.js's stream, opened (or opening) before this script ran; null starts anew.
async function start(booted = null) {
  const src = params.get('src');
  if (!src) { showError('no stream given: open this page with ?src=URL of a .mocast file'); return; }
  // The previous stream's decoder is freed once its loop has returned (at once if it had).
  if (stream) {
    stream.cancel();
    if (stream.finished) stream.dec.free();
  }
  anim.session = null;
  anim.colors = null;
  const mine = booted ? booted.stream : new RangeStream(mod, new URL(src, location.href).href, settings());
  stream = mine;
  state.startMs = performance.now();
  state.log = [];  // per run of the stream: a restart (new k1/k2) starts a new log
  setPhase('loading', 'fetching the base packet');
  try {
    await (booted ? booted.opened : mine.openBase());
    if (stream !== mine) return;
    for (const k of ['baseRequestMs', 'baseResponseMs', 'baseInMs', 'openMs']) state[k] = mine[k];
    // The page's first run shows one frame first; a restart (new k1/k2) keeps playing the
    // animation it has until the new base's is in.
    if (!mesh) {
      showFirstFrame(mine);
      await afterPresent();
      if (stream !== mine) return;
    }
    onPayload(0);
    await mine.refine((c) => { if (stream === mine) onPayload(c); }, (r) => { if (stream === mine) onEnd(r); });
  } catch (e) {
    if (stream === mine) showError(e instanceof StreamError ? e.message : `unexpected error: ${e.message || e}`);
  } finally {
    if (stream === mine) mine.finished = true;
    else mine.dec.free();
  }
}

function wirePanel() {
  if (params.has('target')) $('c-target').value = params.get('target');
  if (params.has('cap')) $('c-cap').value = params.get('cap');
  if (params.has('k1')) $('c-k1').value = params.get('k1');
  if (params.has('k2')) $('c-k2').value = params.get('k2');
  $('c-color').value = anim.colorMode;
  $('c-target').addEventListener('change', () => stream && stream.setLimits(settings().targetKg));
  $('c-cap').addEventListener('change', () => { if (stream) { stream.setCap(settings().capBitsPerS); updatePanel(stream); } });
  $('c-stop').addEventListener('click', () => stream && stream.stop());
  $('c-continue').addEventListener('click', () => { if (stream) { stream.continueRun(); setPhase('refining', 'continuing'); } });
  // New frame skipping restarts from the base packet, as in mocast-view; playback goes on.
  for (const id of ['c-k1', 'c-k2']) $(id).addEventListener('change', () => start());
  $('c-color').addEventListener('change', () => { anim.colorMode = $('c-color').value; refreshColors(); });
  $('c-pause').addEventListener('click', () => { anim.paused = !anim.paused; $('c-pause').textContent = anim.paused ? 'play' : 'pause'; });
  $('c-export').addEventListener('click', async () => {
    const glb = await exportGlb();
    const a = document.createElement('a');
    a.href = URL.createObjectURL(new Blob([glb], { type: 'model/gltf-binary' }));
    a.download = (params.get('src') || 'stream').split('/').pop().replace(/\.mocast$/, '') + '.glb';
    a.click();
  });
  if (params.has('frame')) { anim.paused = true; anim.frame = Number(params.get('frame')) || 0; }
}

// The current reconstruction as a GLB laid out as three.js's MDDLoader builds a cache (and as
// `mocast decode -o x.glb` writes): one morph target per frame and a weights track one-hot on
// frame k at time k / fps, exported by three.js's GLTFExporter.
async function exportGlb() {
  const n3 = anim.numVertices * 3, f = anim.numFrames;
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(anim.positions.slice(0, n3), 3));
  geometry.setIndex(new THREE.BufferAttribute(anim.triangles, 1));
  geometry.morphAttributes.position = [];
  for (let k = 0; k < f; ++k) {
    geometry.morphAttributes.position.push(new THREE.BufferAttribute(anim.positions.slice(k * n3, (k + 1) * n3), 3));
  }
  geometry.morphTargetsRelative = false;
  const exported = new THREE.Mesh(geometry, new THREE.MeshStandardMaterial());
  exported.name = 'mocast';
  exported.updateMorphTargets();
  const times = new Float32Array(f), values = new Float32Array(f * f);
  for (let k = 0; k < f; ++k) { times[k] = k / anim.frameRate; values[k * f + k] = 1; }
  const clip = new THREE.AnimationClip('mocast', -1, [new THREE.NumberKeyframeTrack('.morphTargetInfluences', times, values)]);
  // Loaded when first used: the page's first frame does not wait for it.
  const { GLTFExporter } = await import('three/addons/exporters/GLTFExporter.js');
  return new GLTFExporter().parseAsync(exported, { binary: true, animations: [clip] });
}

// ---------------------------------------------------------------------------------------------
// Hooks for scripts and tests
// ---------------------------------------------------------------------------------------------

// Mean absolute difference per channel (0..255) between two RGBA captures, and the fraction
// of pixels that differ from the background by more than 8 (non-blank check).
function capture() {
  render();
  const gl = renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const px = new Uint8Array(w * h * 4);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
  return px;
}
const captures = {};

window.mocastViewer = {
  state,
  exportGlb,
  // A GLB (ArrayBuffer) through three.js's GLTFLoader, the page's own three.js: the glTF.
  async parseGlb(buffer) {
    const { GLTFLoader } = await import('three/addons/loaders/GLTFLoader.js');
    return new GLTFLoader().parseAsync(buffer, '');
  },
  get frames() { return anim.numFrames; },
  setFrame(f) { anim.paused = true; anim.frame = f; drawFrame(); render(); },
  // Replaces the shown positions (e.g. a native decode, for a reference picture).
  showPositions(positions) { anim.positions = positions; anim.version++; drawFrame(); render(); },
  positions() { return anim.positions; },
  // The frame the page reconstructed alone and drew first (state.firstFrame).
  firstFramePositions() { return firstFramePositions; },
  capture(name) {
    const px = capture();
    captures[name] = px;
    const bg = [0x20, 0x24, 0x28];
    let differing = 0;
    for (let i = 0; i < px.length; i += 4) {
      if (Math.abs(px[i] - bg[0]) + Math.abs(px[i + 1] - bg[1]) + Math.abs(px[i + 2] - bg[2]) > 24) ++differing;
    }
    return { width: renderer.getContext().drawingBufferWidth, nonBackground: differing / (px.length / 4) };
  },
  difference(a, b) {
    const x = captures[a], y = captures[b];
    let sum = 0;
    for (let i = 0; i < x.length; i += 4) sum += Math.abs(x[i] - y[i]) + Math.abs(x[i + 1] - y[i + 1]) + Math.abs(x[i + 2] - y[i + 2]);
    return sum / (x.length / 4 * 3);
  },
  // Decodes a whole file already in memory, `runs` times, and returns the best wall time (ms)
  // of open + every chunk + reconstruct: the decoder's cost without the network.
  async benchDecode(url, runs = 5) {
    const bytes = new Uint8Array(await (await fetch(url)).arrayBuffer());
    let best = Infinity;
    for (let r = 0; r < runs; ++r) {
      const dec = new Decoder(mod);
      const t0 = performance.now();
      dec.readIndex(bytes.subarray(0, dec.headerSize(bytes)));
      dec.open(bytes.subarray(0, dec.baseEnd), 1, 1);
      for (let c = 1; c < dec.chunkCount; ++c) {
        const off = dec.chunkOffset(c);
        dec.addChunk(bytes.subarray(off, off + dec.chunkLength(c)));
      }
      dec.reconstruct();
      best = Math.min(best, performance.now() - t0);
      dec.free();
    }
    return best;
  },
};

// ---------------------------------------------------------------------------------------------

wirePanel();
(async () => {
  let booted;
  try {
    booted = await window.mocastBoot;
    mod = booted.mod;
    state.moduleMs = booted.moduleMs;
  } catch (e) {
    showError(`cannot load the WebAssembly decoder: ${e.message || e}`);
    return;
  }
  try {
    if (params.get('ref')) original = await readPc2(new URL(params.get('ref'), location.href).href);
  } catch (e) {
    showError(e.message);
    return;
  }
  start(booted.stream ? booted : null);
})();
