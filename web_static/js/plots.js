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

/** Line chart in `el`. series: [{label, values, scale?, dash?, color?, width?, spanGaps?}], x: array. */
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
  onCleanup(() => { ro.disconnect(); plot.destroy(); });
  return plot;
}

/** Draws vertical marker lines at x values (in x-scale units) with labels. */
export function vMarkers(markers) {
  return {
    draw: [(u) => {
      const { ctx } = u;
      const { top, height } = u.bbox;
      ctx.save();
      for (const m of markers) {
        if (typeof m.x !== 'number') continue;
        const px = Math.round(u.valToPos(m.x, 'x', true));
        ctx.strokeStyle = m.color || '#6e7781';
        ctx.lineWidth = 1.5 * uPlot.pxRatio;
        ctx.setLineDash([6 * uPlot.pxRatio, 4 * uPlot.pxRatio]);
        ctx.beginPath();
        ctx.moveTo(px, top);
        ctx.lineTo(px, top + height);
        ctx.stroke();
        ctx.setLineDash([]);
        ctx.fillStyle = m.color || '#57606a';
        ctx.font = `${11 * uPlot.pxRatio}px system-ui, sans-serif`;
        ctx.fillText(m.label, px + 4 * uPlot.pxRatio, top + 12 * uPlot.pxRatio);
      }
      ctx.restore();
    }],
  };
}

const ENERGY_SERIES = [
  ['colon_kinetic_j', 'colon kinetic (J)'], ['colon_internal_j', 'colon internal (J)'],
  ['scope_kinetic_j', 'scope kinetic (J)'], ['scope_internal_j', 'scope internal (J)'],
  ['contact_j', 'contact (J)'], ['damping_j', 'damping (J)'], ['external_work_j', 'external work (J)'],
];

/** Kinetic/internal ratio, null where the internal energy is too small to divide by. */
function ratio(ke, ie) {
  const peak = Math.max(1e-30, ...ie.map((v) => Math.abs(v ?? 0)));
  return ke.map((k, i) => (ie[i] > 1e-6 * peak && k > 0 ? k / ie[i] : null));  // log axis: positive only
}

function energyData(e) {
  const t = e.t_s || [];
  const present = ENERGY_SERIES.filter(([k]) => Array.isArray(e[k]));
  const extra = Object.keys(e).filter((k) => k.endsWith('_j') && !ENERGY_SERIES.some(([n]) => n === k) && Array.isArray(e[k]));
  const series = [...present, ...extra.map((k) => [k, k.replace(/_j$/, ' (J)').replace(/_/g, ' ')])]
    .map(([k, label]) => ({ label, values: e[k] }));
  const ratios = [];
  if (e.colon_kinetic_j && e.colon_internal_j) ratios.push({ label: 'colon kinetic/internal', values: ratio(e.colon_kinetic_j, e.colon_internal_j) });
  if (e.scope_kinetic_j && e.scope_internal_j) ratios.push({ label: 'scope kinetic/internal', values: ratio(e.scope_kinetic_j, e.scope_internal_j), color: COLORS[2] });
  ratios.push({ label: '10 % limit', values: t.map(() => 0.1), color: '#cf222e', dash: [6, 4], width: 1.2 });
  return { t, series, ratios };
}

/**
 * Every energy curve (J) plus the colon and scope kinetic/internal ratios with the 10 % line.
 * Returns {update(e)} to redraw with a longer series of the same columns.
 */
export function energyPlot(el, e, releaseTime) {
  const d = energyData(e);
  const markers = vMarkers([{ x: releaseTime, label: 'release' }]);
  const a = el.appendChild(document.createElement('div'));
  a.className = 'plot';
  a.dataset.plot = 'energies';
  const pa = lineChart(a, { x: d.t, xLabel: 't (s)', series: d.series, title: 'Energies', axes: [{ label: 'energy (J)' }], hooks: markers });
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
  el.dataset.samples = String(d.t.length);
  return {
    update(e2) {
      const n = energyData(e2);
      if (n.series.length !== d.series.length || n.ratios.length !== d.ratios.length) return false;
      pa.setData([n.t, ...n.series.map((s) => s.values)]);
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
 * Transverse and lateral deformation (mm) and insertion force (N, right axis), release time
 * marked. Returns {update(d)}.
 */
export function deformationPlot(el, d, releaseTime) {
  const series = deformationSeries(d);
  const div = el.appendChild(document.createElement('div'));
  div.className = 'plot';
  div.dataset.plot = 'deformation';
  const p = lineChart(div, {
    x: d.t_s || [], xLabel: 't (s)', series, title: 'Transverse colon deformation and insertion force',
    scales: { mm: {}, N: {} }, height: 280,
    axes: [{ scale: 'mm', label: 'deformation (mm)' }, { scale: 'N', side: 1, label: 'force (N)', grid: { show: false } }],
    hooks: vMarkers([{ x: releaseTime, label: `release ${typeof releaseTime === 'number' ? `${releaseTime} s` : ''}` }]),
  });
  el.dataset.samples = String((d.t_s || []).length);
  return {
    update(d2) {
      const s2 = deformationSeries(d2);
      if (s2.length !== series.length) return false;
      p.setData([d2.t_s || [], ...s2.map((s) => s.values)]);
      el.dataset.samples = String((d2.t_s || []).length);
      return true;
    },
  };
}
