// 3D view of colon (triangles) and scope (segments) at one stored frame, coloured by a per-node
// field (displacement magnitude by default; the player passes wall stretch) with the contact
// region drawn on top. Lengths in mm on screen.
import * as THREE from 'three';
import { OrbitControls } from '../vendor/three/OrbitControls.js';
import { onCleanup } from './util.js';
import { displacementField, scaledPositions } from './field3d.js';

/** First array-valued member among `keys` of `o`. */
function pick(o, keys) {
  if (!o) return undefined;
  for (const k of keys) if (o[k] !== undefined && o[k] !== null) return o[k];
  return undefined;
}

/** Positions as a flat Float32Array in mm. Accepts flat [x,y,z,...] or [[x,y,z],...], in m or mm. */
function positionsMm(arr, unit) {
  if (!arr) return new Float32Array(0);
  const flat = Array.isArray(arr[0]) ? arr.flat() : arr;
  const s = unit === 'm' ? 1000 : 1;
  return Float32Array.from(flat, (v) => v * s);
}
const flatInts = (arr) => (arr ? Uint32Array.from(Array.isArray(arr[0]) ? arr.flat() : arr) : new Uint32Array(0));

/** Finds node positions for `part` (colon|scope), in mm, wherever the API puts them. */
function nodesOf(o, part) {
  const nested = o?.[part];
  const mm = pick(nested, ['nodes_mm', 'positions_mm', 'x_mm']) ?? pick(o, [`${part}_nodes_mm`, `${part}_positions_mm`]);
  if (mm) return positionsMm(mm, 'mm');
  const m = pick(nested, ['nodes_m', 'positions_m', 'x_m']) ?? pick(o, [`${part}_nodes_m`, `${part}_positions_m`]);
  if (m) return positionsMm(m, 'm');
  const bare = pick(nested, ['nodes', 'positions']);
  return positionsMm(bare, 'mm');
}

/** Normalises GET /mesh: {colon: {x, tri}, scope: {x, seg}} with x flat mm. */
export function normaliseMesh(m) {
  return {
    colon: { x: nodesOf(m, 'colon'), tri: flatInts(pick(m?.colon, ['triangles', 'tri', 'faces']) ?? pick(m, ['colon_triangles'])) },
    scope: { x: nodesOf(m, 'scope'), seg: flatInts(pick(m?.scope, ['segments', 'seg', 'edges']) ?? pick(m, ['scope_segments'])) },
  };
}

/** Normalises GET /frames: {t_s, times, colon (flat mm), scope (flat mm)}. */
export function normaliseFrame(f) {
  return {
    t_s: pick(f, ['t_s', 'time_s']),
    times: pick(f, ['frame_times_s', 'times_s', 'frame_times']) || [],
    colon: nodesOf(f, 'colon'),
    scope: nodesOf(f, 'scope'),
  };
}

// Turbo colour map, 7 stops (Google AI, 2019), matching .colorbar in app.css.
const STOPS = [[0x30, 0x12, 0x3b], [0x46, 0x86, 0xfb], [0x1a, 0xe4, 0xb6], [0xa2, 0xfc, 0x3c], [0xfa, 0xba, 0x39], [0xe4, 0x46, 0x0a], [0x7a, 0x04, 0x03]];
function colour(s, out, i) {
  const x = Math.max(0, Math.min(1, s)) * (STOPS.length - 1);
  const k = Math.min(STOPS.length - 2, Math.floor(x));
  const f = x - k;
  for (let c = 0; c < 3; c++) out[i + c] = (STOPS[k][c] + f * (STOPS[k + 1][c] - STOPS[k][c])) / 255;
}

/**
 * Creates the viewer in `el`; returns {show(frame, opts)}. `legend` (optional) gets a one-line
 * text of the frame. Without opts, show() colours by displacement magnitude from 0 to
 * max(scaleMm, the frame's maximum); the player passes opts:
 *   field: Float32Array per colon node; lo, hi: its colour range;
 *   contact: Uint8Array mask of colon nodes drawn in the contact colour;
 *   scale: displacement scale factor for drawing the colon (X + scale (x − X)).
 */
export function createViewer(el, mesh, legend, { scaleMm } = {}) {
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
  el.append(renderer.domElement);
  renderer.domElement.setAttribute('aria-label', '3D view of colon and scope; drag to rotate, scroll to zoom');
  renderer.domElement.setAttribute('role', 'img');
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x111111);
  const camera = new THREE.PerspectiveCamera(40, 1, 1, 1e5);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.listenToKeyEvents(el);
  scene.add(new THREE.AmbientLight(0xffffff, 1.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(1, 2, 3);
  scene.add(sun);

  const nc = mesh.colon.x.length / 3;
  const cg = new THREE.BufferGeometry();
  cg.setAttribute('position', new THREE.BufferAttribute(mesh.colon.x.slice(), 3));
  cg.setAttribute('color', new THREE.BufferAttribute(new Float32Array(nc * 3), 3));
  if (mesh.colon.tri.length) cg.setIndex(new THREE.BufferAttribute(mesh.colon.tri, 1));
  cg.computeVertexNormals();
  const colon = new THREE.Mesh(cg, new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide, transparent: true, opacity: 0.85 }));
  scene.add(colon);

  const sg = new THREE.BufferGeometry();
  sg.setAttribute('position', new THREE.BufferAttribute(mesh.scope.x.slice(), 3));
  if (mesh.scope.seg.length) sg.setIndex(new THREE.BufferAttribute(mesh.scope.seg, 1));
  const scope = new THREE.LineSegments(sg, new THREE.LineBasicMaterial({ color: 0xffffff }));
  scene.add(scope);

  cg.computeBoundingSphere();
  const bs = cg.boundingSphere || new THREE.Sphere(new THREE.Vector3(), 100);
  controls.target.copy(bs.center);
  camera.position.copy(bs.center).add(new THREE.Vector3(0, 0, Math.max(50, bs.radius) * 2.6));
  camera.near = Math.max(0.1, bs.radius / 100);
  camera.far = bs.radius * 50;
  camera.updateProjectionMatrix();

  const resize = () => {
    const w = el.clientWidth || 600, hgt = el.clientHeight || 400;
    renderer.setSize(w, hgt, false);
    camera.aspect = w / hgt;
    camera.updateProjectionMatrix();
    render();
  };
  let pending = false;
  const render = () => {
    if (pending) return;
    pending = true;
    requestAnimationFrame(() => { pending = false; renderer.render(scene, camera); });
  };
  controls.addEventListener('change', render);
  const ro = new ResizeObserver(resize);
  ro.observe(el);
  resize();

  const CONTACT = [1.0, 0.2, 0.9];  // magenta, outside the Turbo map
  function show(frame, opts = {}) {
    const pos = cg.getAttribute('position');
    const col = cg.getAttribute('color');
    const cur = frame.colon.length === mesh.colon.x.length ? frame.colon : mesh.colon.x;
    const k = opts.scale > 0 ? opts.scale : 1;
    pos.array.set(k === 1 ? cur : scaledPositions(mesh.colon.x, cur, k));
    const d = opts.field ?? displacementField(mesh.colon.x, cur);
    let frameMax = 0;
    for (const v of d) frameMax = Math.max(frameMax, v);
    const lo = opts.field ? opts.lo : 0;
    const hi = opts.field ? opts.hi : (scaleMm > 0 ? Math.max(scaleMm, frameMax) : frameMax);
    const span = hi - lo;
    for (let i = 0; i < nc; i++) {
      if (opts.contact?.[i]) { col.array.set(CONTACT, 3 * i); continue; }
      colour(span > 0 ? (d[i] - lo) / span : 0, col.array, 3 * i);
    }
    pos.needsUpdate = true;
    col.needsUpdate = true;
    cg.computeVertexNormals();
    const sp = sg.getAttribute('position');
    if (frame.scope.length === sp.array.length) { sp.array.set(frame.scope); sp.needsUpdate = true; }
    if (legend && !opts.field) legend.textContent = `t = ${typeof frame.t_s === 'number' ? frame.t_s.toFixed(3) : '?'} s · max |u| ${frameMax.toFixed(1)} mm · colours 0 to ${hi.toFixed(1)} mm`;
    render();
    return frameMax;
  }

  onCleanup(() => { ro.disconnect(); controls.dispose(); renderer.dispose(); cg.dispose(); sg.dispose(); });
  return { show };
}
