// uPlot wrappers: energy, deformation and generic line charts that follow their container's width.
import uPlot from '../vendor/uplot/uPlot.esm.js';
import { onCleanup } from './util.js';

const COLORS = ['#0b5cad', '#cf222e', '#1a7f37', '#9a6700', '#8250df', '#bf3989', '#57606a', '#0a7a8f'];

/** Axis tick text: 4 significant digits, exponent outside [1e-3, 1e5). */
export function tick(v) {
  if (v === null || v === undefined) return '';
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a < 1e-3 || a >= 1e5) return v.toExponential(1).replace('e', 'e');
  return String(Number(v.toPrecision(4)));
}
const tickValues = (u, splits) => splits.map(tick);

/**
 * Line chart in `el`. series: [{label, values, scale?, dash?, color?, width?, spanGaps?, value?}],
 * x: array. Returns the uPlot instance; its `dispose()` removes it before the view is left.
 */
export function lineChart(el, { x, xLabel, series, scales = {}, axes = [], height = 260, title, hooks, xRange }) {
  const data = [x, ...series.map((s) => s.values)];
  const opts = {
    title,
    width: Math.max(280, el.clientWidth || 600),
    height,
    scales: { x: { time: false, ...(xRange ? { range: xRange } : {}) }, ...scales },
    axes: [{ label: xLabel, values: tickValues }, ...axes.map((a) => ({ values: tickValues, size: 60, ...a }))],
    series: [{ label: xLabel }, ...series.map((s, i) => ({
      label: s.label,
      scale: s.scale || 'y',
      stroke: s.color || COLORS[i % COLORS.length],
      width: s.width ?? 1.6,
      dash: s.dash,
      spanGaps: s.spanGaps ?? false,
      points: { show: s.points ?? false },
      ...(s.value ? { value: s.value } : {}),
    }))],
    legend: { live: true },
    cursor: { focus: { prox: 16 } },
    hooks: hooks || {},
  };
  el.setAttribute('role', 'figure');
  el.setAttribute('aria-label', `${title ? `${title}: ` : ''}${series.map((s) => s.label).join(', ')} against ${xLabel}`);
  const plot = new uPlot(opts, data, el);
  const ro = new ResizeObserver(() => {
    const w = Math.max(280, el.clientWidth);
    if (Math.abs(w - plot.width) > 4) plot.setSize({ width: w, height });
  });
  ro.observe(el);
  let disposed = false;
  plot.dispose = () => {
    if (disposed) return;
    disposed = true;
    ro.disconnect();
    plot.destroy();
  };
  onCleanup(plot.dispose);
  return plot;
}

/**
 * Draws vertical marker lines at x values (in x-scale units) with labels: [{x, label, color?}].
 * The array is read at every draw, so a caller may change its contents and redraw.
 */
export function vMarkers(markers) {
  return {
    draw: [(u) => {
      const { ctx } = u;
      const { top, height } = u.bbox;
      ctx.save();
      ctx.font = `${11 * uPlot.pxRatio}px system-ui, sans-serif`;
      ctx.textAlign = 'left';  // the axes leave their own alignment on the context
      ctx.textBaseline = 'alphabetic';
      // A label that would run into the previous one goes on the next line.
      let prevEnd = -Infinity, row = 0;
      for (const m of [...markers].filter((x) => typeof x.x === 'number').sort((a, b) => a.x - b.x)) {
        const px = Math.round(u.valToPos(m.x, 'x', true));
        row = px + 4 * uPlot.pxRatio < prevEnd ? row + 1 : 0;
        prevEnd = Math.max(row ? prevEnd : -Infinity, px + 4 * uPlot.pxRatio + ctx.measureText(m.label).width + 6 * uPlot.pxRatio);
        ctx.strokeStyle = m.color || '#6e7781';
        ctx.lineWidth = 1.5 * uPlot.pxRatio;
        ctx.setLineDash([6 * uPlot.pxRatio, 4 * uPlot.pxRatio]);
        ctx.beginPath();
        ctx.moveTo(px, top);
        ctx.lineTo(px, top + height);
        ctx.stroke();
        ctx.setLineDash([]);
        ctx.fillStyle = m.color || '#57606a';
        ctx.fillText(m.label, px + 4 * uPlot.pxRatio, top + (12 + 13 * row) * uPlot.pxRatio);
      }
      ctx.restore();
    }],
  };
}

/** Time markers of a job's plots: an array of {x, label, kind?, color?} (a bare number: the release time). */
function markerList(m) {
  const list = typeof m === 'number' ? [{ x: m, label: `release ${m} s`, kind: 'release' }]
    : Array.isArray(m) ? m.filter((x) => typeof x?.x === 'number').map((x) => ({ ...x })) : [];
  return list;
}
/** Mirrors the markers on `el` (data-marker-<kind> = x, s) for tests and scripts. */
function mirrorMarkers(el, list) {
  for (const k of Object.keys(el.dataset)) if (k.startsWith('marker')) delete el.dataset[k];
  for (const m of list) if (m.kind) el.dataset[`marker${m.kind.replace(/(^|-)(\w)/g, (_, __, c) => c.toUpperCase())}`] = String(m.x);
}
/** Replaces the contents of `shared` (the array vMarkers reads) and redraws the plots. */
function setMarkersOn(shared, el, next, plots) {
  shared.splice(0, shared.length, ...markerList(next));
  mirrorMarkers(el, shared);
  for (const p of plots()) p?.redraw(false, true);
}

const ENERGY_SERIES = [
  ['colon_kinetic_j', 'colon kinetic'], ['colon_internal_j', 'colon internal'],
  ['scope_kinetic_j', 'scope kinetic'], ['scope_internal_j', 'scope internal'],
  ['contact_j', 'contact'], ['damping_j', 'damping'], ['external_work_j', 'external work'],
];

/** The log energy axis spans at most this many decades below its top (1e-12 of the largest). */
const LOG_DECADES = 12;
const SCALE_KEY = 'colonsim.energyScale';
let energyScale = null;  // 'log' | 'linear': the last choice, kept across redraws and views
let energyPlots = 0;     // radio group names

function savedScale() {
  if (energyScale) return energyScale;
  let v = null;
  try { v = localStorage.getItem(SCALE_KEY); } catch { /* storage unavailable */ }
  energyScale = v === 'linear' ? 'linear' : 'log';
  return energyScale;
}
function saveScale(v) {
  energyScale = v;
  try { localStorage.setItem(SCALE_KEY, v); } catch { /* storage unavailable */ }
}

/** Kinetic/internal ratio, null where the internal energy is too small to divide by. */
function ratio(ke, ie) {
  const peak = Math.max(1e-30, ...ie.map((v) => Math.abs(v ?? 0)));
  return ke.map((k, i) => (ie[i] > 1e-6 * peak && k > 0 ? k / ie[i] : null));  // log axis: positive only
}

function energyData(e) {
  const t = e.t_s || [];
  const present = ENERGY_SERIES.filter(([k]) => Array.isArray(e[k]));
  const extra = Object.keys(e).filter((k) => k.endsWith('_j') && !ENERGY_SERIES.some(([n]) => n === k) && Array.isArray(e[k]));
  const series = [...present, ...extra.map((k) => [k, k.replace(/_j$/, '').replace(/_/g, ' ')])]
    .map(([k, name]) => ({ key: k, name, values: e[k] }));
  const ratios = [];
  if (e.colon_kinetic_j && e.colon_internal_j) ratios.push({ label: 'colon kinetic/internal', values: ratio(e.colon_kinetic_j, e.colon_internal_j) });
  if (e.scope_kinetic_j && e.scope_internal_j) ratios.push({ label: 'scope kinetic/internal', values: ratio(e.scope_kinetic_j, e.scope_internal_j), color: COLORS[2] });
  ratios.push({ label: '10 % limit', values: t.map(() => 0.1), color: '#cf222e', dash: [6, 4], width: 1.2 });
  return { t, series, ratios };
}

/** mJ while every energy stays below 1 J in magnitude, J from 1 J on. */
function energyUnit(series) {
  let peak = 0;
  for (const s of series) for (const v of s.values) if (typeof v === 'number' && Number.isFinite(v)) peak = Math.max(peak, Math.abs(v));
  return peak < 1 ? { name: 'mJ', factor: 1e3 } : { name: 'J', factor: 1 };
}

/** Plotted values: in the unit, and on the log axis null where not positive (a gap, not -inf). */
function scaled(values, unit, log) {
  return values.map((v) => {
    if (typeof v !== 'number' || !Number.isFinite(v)) return null;
    const w = v * unit.factor;
    return log && !(w > 0) ? null : w;
  });
}

/**
 * Log axis range: whole decades around the positive data, at most LOG_DECADES deep, one decade
 * more where the data come within 0.1 decade of an end (a constant series would lie on the frame).
 */
function logRange(u, min, max) {
  if (!(max > 0)) return [1e-3, 1];  // nothing positive yet: an empty three-decade axis
  const top = Math.log10(max);
  const bottom = Math.log10(min > 0 ? min : max);
  let hi = Math.ceil(top);
  if (hi - top < 0.1) hi += 1;
  let lo = Math.floor(bottom);
  if (bottom - lo < 0.1) lo -= 1;
  lo = Math.max(lo, hi - LOG_DECADES);
  return [10 ** lo, 10 ** hi];
}

/** Ticks and grid lines on whole decades only, one in two or more where 28 px a label do not fit. */
function decadeSplits(u, axisIdx, min, max) {
  const lo = Math.round(Math.log10(min)), hi = Math.round(Math.log10(max));
  const room = Math.max(2, Math.floor(u.bbox.height / uPlot.pxRatio / 28));
  const step = Math.max(1, Math.ceil((hi - lo) / room));
  const out = [];
  for (let k = hi; k >= lo; k -= step) out.unshift(10 ** k);
  return out;
}

/** Decade tick text: 0.001 to 10000 as numbers, 1e-7 beyond. */
const decadeValues = (u, splits) => splits.map((v) => {
  if (v === null || v === undefined) return '';
  return v >= 1e-3 && v < 1e5 ? tick(v) : `1e${Math.round(Math.log10(v))}`;
});

const legendValue = (u, v) => (v === null || v === undefined ? '--' : tick(v));

/**
 * Every energy curve plus the colon and scope kinetic/internal ratios with the 10 % line. The
 * energies are in mJ while all stay below 1 J, on a log axis (values <= 0 left out) or a linear
 * one, chosen with the "Energy axis" radios; the choice is kept across updates and views.
 * Returns {update(e)} to redraw with a longer series of the same columns.
 */
export function energyPlot(el, e, markerSpec) {
  let d = energyData(e);
  const shared = markerList(markerSpec);
  mirrorMarkers(el, shared);
  const markers = vMarkers(shared);

  const controls = el.appendChild(document.createElement('fieldset'));
  controls.className = 'plot-toggle';
  const legend = controls.appendChild(document.createElement('legend'));
  legend.textContent = 'Energy axis';
  const radios = {};
  const group = `energy-scale-${++energyPlots}`;
  for (const v of ['linear', 'log']) {
    const label = controls.appendChild(document.createElement('label'));
    const input = label.appendChild(document.createElement('input'));
    input.type = 'radio';
    input.name = group;
    input.value = v;
    label.append(` ${v}`);
    radios[v] = input;
  }

  const a = el.appendChild(document.createElement('div'));
  a.className = 'plot';
  a.dataset.plot = 'energies';
  const note = el.appendChild(document.createElement('p'));
  note.className = 'muted plot-note';
  note.dataset.role = 'log-note';

  let mode = savedScale();
  let unit = energyUnit(d.series);
  let pa = null;

  /** Mirrors the chart's state on data attributes for tests and scripts. */
  function mirror(u) {
    a.dataset.scale = mode;
    a.dataset.unit = unit.name;
    a.dataset.yMin = String(u.scales.y.min);
    a.dataset.yMax = String(u.scales.y.max);
  }

  function noteText() {
    if (mode !== 'log') return '';
    const none = d.series.filter((s) => !s.values.some((v) => v > 0)).map((s) => s.name);
    return `Log axis: values at or below 0 are left out${none.length ? `; never above 0, so not drawn: ${none.join(', ')}` : ''}.`;
  }

  function plotData() {
    return [d.t, ...d.series.map((s) => scaled(s.values, unit, mode === 'log'))];
  }

  function draw() {
    pa?.dispose();
    a.replaceChildren();
    const log = mode === 'log';
    const values = plotData();
    pa = lineChart(a, {
      x: d.t, xLabel: 't (s)', title: 'Energies',
      series: d.series.map((s, i) => ({ label: `${s.name} (${unit.name})`, values: values[i + 1], value: legendValue })),
      scales: log ? { y: { distr: 3, log: 10, range: logRange } } : {},
      axes: [{ label: `energy (${unit.name}${log ? ', log' : ''})`, ...(log ? { splits: decadeSplits, filter: (u, splits) => splits, values: decadeValues } : {}) }],
      hooks: { ...markers, setScale: [(u, key) => { if (key === 'y') mirror(u); }] },
    });
    a.uplot = pa;
    mirror(pa);
    radios[mode].checked = true;
    note.textContent = noteText();
    note.hidden = !note.textContent;
  }

  for (const r of Object.values(radios)) {
    r.addEventListener('change', () => {
      if (!r.checked || r.value === mode) return;
      mode = r.value;
      saveScale(mode);
      draw();
    });
  }
  draw();

  const b = el.appendChild(document.createElement('div'));
  b.className = 'plot';
  b.dataset.plot = 'ratio';
  const pb = lineChart(b, {
    x: d.t, xLabel: 't (s)', title: 'Kinetic / internal energy (quasi-static below 10 %)', height: 200,
    series: d.ratios,
    scales: { y: { distr: 3, log: 10 } },
    axes: [{ label: 'ratio (1, log)' }],
    hooks: markers,
  });
  b.uplot = pb;
  el.dataset.samples = String(d.t.length);
  return {
    /** Replaces the time markers ([{x, label, kind?, color?}]) and redraws. */
    setMarkers(next) { setMarkersOn(shared, el, next, () => [pa, pb]); },
    update(e2) {
      const n = energyData(e2);
      if (n.series.length !== d.series.length || n.ratios.length !== d.ratios.length) return false;
      d = n;
      const u2 = energyUnit(d.series);
      if (u2.name !== unit.name) {
        unit = u2;
        draw();  // labels and axis name change with the unit
      } else {
        pa.setData(plotData());
        note.textContent = noteText();
        note.hidden = !note.textContent;
      }
      pb.setData([n.t, ...n.ratios.map((s) => s.values)]);
      el.dataset.samples = String(n.t.length);
      return true;
    },
  };
}

function deformationSeries(d) {
  const series = [
    { label: 'transverse deformation (mm)', values: d.transverse_deformation_mm || [], scale: 'mm' },
    { label: 'lateral deformation (mm)', values: d.lateral_deformation_mm || [], scale: 'mm' },
  ];
  if (d.insertion_force_n) series.push({ label: 'insertion force (N)', values: d.insertion_force_n, scale: 'N', color: COLORS[3] });
  return series;
}

/**
 * Transverse and lateral deformation (mm) and insertion force (N, right axis), with time
 * markers (the release and, once known, the drive stop). Returns {update(d), setMarkers(m)}.
 */
export function deformationPlot(el, d, markerSpec) {
  const series = deformationSeries(d);
  const shared = markerList(markerSpec);
  mirrorMarkers(el, shared);
  const div = el.appendChild(document.createElement('div'));
  div.className = 'plot';
  div.dataset.plot = 'deformation';
  const p = lineChart(div, {
    x: d.t_s || [], xLabel: 't (s)', series, title: 'Transverse colon deformation and insertion force',
    scales: { mm: {}, N: {} }, height: 280,
    axes: [{ scale: 'mm', label: 'deformation (mm)' }, { scale: 'N', side: 1, label: 'force (N)', grid: { show: false } }],
    hooks: vMarkers(shared),
  });
  div.uplot = p;
  el.dataset.samples = String((d.t_s || []).length);
  return {
    /** Replaces the time markers ([{x, label, kind?, color?}]) and redraws. */
    setMarkers(next) { setMarkersOn(shared, el, next, () => [p]); },
    update(d2) {
      const s2 = deformationSeries(d2);
      if (s2.length !== series.length) return false;
      p.setData([d2.t_s || [], ...s2.map((s) => s.values)]);
      el.dataset.samples = String((d2.t_s || []).length);
      return true;
    },
  };
}
