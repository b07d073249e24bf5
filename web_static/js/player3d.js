// The job page's 3D player: opens at the last stored frame, plays and loops through the frames
// with a time slider, draws the displacement scaled by a factor, colours the wall by
// displacement, largest principal stretch or areal stretch over a per-frame or whole-run range
// with a ticked colour bar, and marks the contact region. Frames load in the background, in
// order, after the last one is shown.
import { h, onCleanup } from './util.js';
import * as api from './api.js';
import { displacementField, stretchField, contactMask, fieldRange, niceTicks } from './field3d.js';

/** The colour fields: [value, label, unit, the range's fixed lower end or null]. */
const FIELDS = [
  ['stretch', 'Wall stretch, largest principal (1)', '', 1],
  ['area', 'Wall areal stretch A/A₀ (1)', '', null],
  ['displacement', 'Displacement magnitude (mm)', ' mm', 0],
];
const FPS = 10;
const CONTACT_TOL_MM = 0.5;  // beyond r + t/2, so that a node within the penalty layer counts

/** Tick marks of the colour bar for [lo, hi]. */
function colourBar(lo, hi, unit, digits) {
  const ticks = niceTicks(lo, hi, 5);
  const bar = h('div', { class: 'colorbar3d', 'aria-hidden': 'true' }, h('div', { class: 'colorbar' }));
  const scale = h('div', { class: 'ticks3d', 'data-testid': 'colorbar-ticks' });
  for (const t of ticks) {
    const f = hi > lo ? (t - lo) / (hi - lo) : 0;
    scale.append(h('span', { style: `left:${(100 * f).toFixed(2)}%`, 'data-tick': String(t) }, t.toFixed(digits)));
  }
  return [bar, scale, h('div', { class: 'muted' }, unit.trim() || 'stretch')];
}

/** 3D player in `card` for job `id`; `result` is its result (for the run's figures). */
export async function render3d(card, id, view, result) {
  const status = h('p', { class: 'muted', role: 'status' }, 'Loading meshes…');
  card.append(status);
  let viewer3d;
  try {
    viewer3d = await import('./view3d.js');
  } catch (e) {
    status.textContent = `3D view unavailable: ${e.message}`;
    return;
  }
  let mesh, last, job;
  try {
    [mesh, last, job] = await Promise.all([
      api.jobPart(id, 'mesh').then(viewer3d.normaliseMesh),
      api.jobPart(id, 'frames').then(viewer3d.normaliseFrame),
      api.getJob(id).catch(() => ({})),
    ]);
    if (!view.alive) return;
  } catch (e) {
    status.textContent = `3D view unavailable: ${e.message}`;
    return;
  }
  if (!mesh.colon.x.length) { status.textContent = '3D view unavailable: the mesh has no colon nodes.'; return; }
  const times = last.times.length ? last.times : [last.t_s ?? 0];
  const n = times.length;
  const frames = new Array(n);
  let lastIndex = times.indexOf(last.t_s);
  if (lastIndex < 0) lastIndex = n - 1;
  frames[lastIndex] = last;
  // Contact reach r + t/2 (+ tolerance) from the resolved spec; without it no contact overlay.
  const res = job?.resolved ?? {};
  const dScope = res.scope?.diameter_mm, tWall = res.colon?.wall_thickness_mm;
  const reach = dScope > 0 && tWall > 0 ? dScope / 2 + tWall / 2 + CONTACT_TOL_MM : null;

  const box = h('div', { class: 'view3d', 'data-testid': 'view3d', tabindex: 0 });
  const legend = h('div', { class: 'legend3d', 'aria-live': 'polite', 'data-testid': 'legend3d' });
  const barBox = h('div', { class: 'legend3d bar3d', 'data-testid': 'colorbar' });
  box.append(barBox, legend);
  const slider = h('input', { type: 'range', id: 'frame-slider', min: 0, max: Math.max(0, n - 1), step: 1, value: lastIndex });
  const tlabel = h('output', { for: 'frame-slider', 'data-testid': 'frame-time' }, `${Number(times[lastIndex] ?? 0).toFixed(3)} s`);
  const play = h('button', { type: 'button', 'data-testid': 'play' }, 'Play');
  const loop = h('input', { type: 'checkbox', id: 'p3-loop', checked: true });
  const field = h('select', { id: 'p3-field' }, ...FIELDS.map(([v, label]) => h('option', { value: v }, label)));
  const range = h('select', { id: 'p3-range' }, h('option', { value: 'frame' }, 'this frame'), h('option', { value: 'run' }, 'whole run (frames loaded)'));
  const scale = h('input', { type: 'number', id: 'p3-scale', min: 1, max: 20, step: 1, value: 1, style: 'width:4.5rem' });
  const contact = h('input', { type: 'checkbox', id: 'p3-contact', checked: reach !== null, disabled: reach === null });
  const loaded = h('span', { class: 'muted', 'data-testid': 'frames-loaded' });
  status.remove();
  card.append(box,
    h('div', { class: 'inline player3d', style: 'margin-top:.5rem' }, play, h('label', { for: 'frame-slider' }, 'Time'), slider, tlabel,
      h('label', {}, loop, ' loop'), loaded),
    h('div', { class: 'inline player3d', style: 'margin-top:.5rem' },
      h('label', { for: 'p3-field' }, 'Colour'), field, h('label', { for: 'p3-range' }, 'range'), range,
      h('label', { for: 'p3-scale' }, 'Deformation ×'), scale,
      h('a', { href: `${api.BASE}/jobs/${encodeURIComponent(id)}/vtk`, download: `job-${id}-vtk.zip`, 'data-testid': 'vtk-download' }, 'VTK for ParaView (zip)'),
      h('label', { title: reach === null ? 'the job has no resolved scope diameter and wall thickness' : `colon nodes within ${reach.toFixed(2)} mm of the scope axis (r + t/2 + ${CONTACT_TOL_MM} mm)` }, contact, ' contact region (magenta)')));
  let viewer;
  try {
    viewer = viewer3d.createViewer(box, mesh, null);
  } catch (e) {
    box.replaceChildren(h('p', { style: 'color:#fff;padding:1rem' }, `3D view needs WebGL: ${e.message}`));
    box.dataset.webgl = 'unavailable';
  }

  const fieldCache = new Map();  // `${kind}:${i}` -> Float32Array
  const fieldOf = (kind, i) => {
    const key = `${kind}:${i}`;
    if (!fieldCache.has(key)) {
      const f = frames[i];
      const cur = f.colon.length === mesh.colon.x.length ? f.colon : mesh.colon.x;
      fieldCache.set(key, kind === 'displacement' ? displacementField(mesh.colon.x, cur) : stretchField(mesh.colon.x, cur, mesh.colon.tri, kind));
    }
    return fieldCache.get(key);
  };
  let current = lastIndex;
  function draw() {
    const f = frames[current];
    if (!f) return;
    const [kind, , unit, fixedLo] = FIELDS.find(([v]) => v === field.value);
    const values = fieldOf(kind, current);
    let [lo, hi] = fieldRange(values);
    if (range.value === 'run') {
      for (let i = 0; i < n; i++) if (frames[i]) { const [a, b] = fieldRange(fieldOf(kind, i)); lo = Math.min(lo, a); hi = Math.max(hi, b); }
    }
    if (fixedLo !== null) lo = Math.min(fixedLo, lo);
    if (!(hi > lo)) hi = lo + (kind === 'displacement' ? 1 : 0.01);
    const cm = contact.checked && reach !== null && f.scope.length ? contactMask(f.colon, f.scope, mesh.scope.seg, reach) : null;
    const k = Math.max(1, Math.min(20, Number(scale.value) || 1));
    if (viewer) viewer.show(f, { field: values, lo, hi, contact: cm?.mask, scale: k });
    const digits = kind === 'displacement' ? 1 : 3;
    barBox.replaceChildren(...colourBar(lo, hi, unit, digits));
    const [, fmax] = fieldRange(values);
    legend.textContent = `t = ${Number(f.t_s).toFixed(3)} s · max ${fmax.toFixed(digits)}${unit}${k !== 1 ? ` · deformation ×${k}` : ''}${cm ? ` · ${cm.count} nodes in contact` : ''}`;
    Object.assign(box.dataset, {
      frameT: String(f.t_s), frameIndex: String(current), colourField: kind, colourLo: String(lo), colourHi: String(hi),
      fieldMax: String(fmax), contactNodes: String(cm ? cm.count : 0), scale: String(k),
    });
  }

  async function frameAt(i) {
    if (!frames[i]) {
      const f = viewer3d.normaliseFrame(await api.jobPart(id, 'frames', `?t_s=${encodeURIComponent(times[i])}`));
      frames[i] = f;
      noteLoaded();
    }
    return frames[i];
  }
  const noteLoaded = () => {
    const k = frames.filter(Boolean).length;
    loaded.textContent = k < n ? `${k} / ${n} frames loaded` : `${n} frames`;
    box.dataset.framesLoaded = String(k);
  };
  noteLoaded();

  let req = 0;
  async function goTo(i) {
    const mine = ++req;
    current = i;
    slider.value = String(i);
    tlabel.textContent = `${Number(times[i]).toFixed(3)} s`;
    try {
      await frameAt(i);
      if (mine !== req || !view.alive) return;
      draw();
    } catch (e) {
      legend.textContent = `frame unavailable: ${e.message}`;
    }
  }
  slider.addEventListener('input', () => { stop(); goTo(Number(slider.value)); });
  for (const c of [field, range, contact]) c.addEventListener('change', draw);
  scale.addEventListener('input', draw);

  let timer = null;
  function stop() {
    if (timer) clearTimeout(timer);
    timer = null;
    play.textContent = 'Play';
    box.dataset.playing = 'false';
  }
  async function tick() {
    let next = current + 1;
    if (next >= n) {
      if (!loop.checked) { stop(); return; }
      next = 0;
    }
    await goTo(next);
    if (timer !== null && view.alive) timer = setTimeout(tick, 1000 / FPS);
  }
  play.addEventListener('click', () => {
    if (timer) { stop(); return; }
    play.textContent = 'Pause';
    box.dataset.playing = 'true';
    if (current >= n - 1 && !loop.checked) current = -1;
    timer = setTimeout(tick, 0);
  });

  draw();
  // Load the other frames in order, two requests at a time, while the last one is on screen.
  let nextToLoad = 0;
  const loader = async () => {
    while (view.alive) {
      const i = nextToLoad++;
      if (i >= n) return;
      if (frames[i]) continue;
      try { await frameAt(i); } catch { return; }
      if (range.value === 'run' && view.alive) draw();
    }
  };
  loader();
  loader();
  onCleanup(stop);
}
