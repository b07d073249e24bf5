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
export function lineChart(el, { x, xLabel, series, scales = {}, axes = [], height = 260, title, hooks, xRange, exportName, bands }) {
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
    // bands: [{series: [i, j], fill}], uPlot's fill between series i and j (1-based, x is 0).
    ...(bands && bands.length ? { bands } : {}),
    legend: { live: true },
    cursor: { focus: { prox: 16 } },
    hooks: hooks || {},
  };
  el.setAttribute('role', 'figure');
  el.setAttribute('aria-label', `${title ? `${title}: ` : ''}${series.map((s) => s.label).join(', ')} against ${xLabel}`);
  const plot = new uPlot(opts, data, el);
  el.uplot = plot;
  const bar = exportBar(plot, exportName || slug(title), title);
  el.append(bar);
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
    bar.remove();
    plot.destroy();
  };
  onCleanup(plot.dispose);
  return plot;
}

/* ---- Export: PNG (the chart's canvas with its title and legend) and SVG (the same data as vectors). ---- */

const slug = (s) => String(s || 'plot').toLowerCase().replace(/[^a-z0-9]+/g, '-').replace(/^-+|-+$/g, '').slice(0, 40) || 'plot';
/** The page part of an export's file name, from the address: "job-12", "study-3", "compare". */
function pageSlug() {
  const m = /^#\/(jobs|studies|calibrations)\/([^/?]+)/.exec(location.hash);
  if (m) return `${{ jobs: 'job', studies: 'study', calibrations: 'calibration' }[m[1]]}-${slug(decodeURIComponent(m[2]))}`;
  const n = /^#\/(\w+)/.exec(location.hash);
  return n ? n[1] : 'colonsim';
}

const FONT = 'system-ui, -apple-system, "Segoe UI", Roboto, sans-serif';
const TITLE_H = 26;   // px above the chart for its title
const LEGEND_ROW = 18;
const xmlEsc = (s) => String(s).replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;').replace(/"/g, '&quot;');
const num = (v) => (Math.round(v * 100) / 100).toString();
const colourOf = (f, u, i) => (typeof f === 'function' ? f(u, i) : f) || '#000';

let measureCtx = null;
function textWidth(text, px = 12) {
  measureCtx = measureCtx || document.createElement('canvas').getContext('2d');
  measureCtx.font = `${px}px ${FONT}`;
  return measureCtx.measureText(text).width;
}

/** The shown series (index, label, colour, width, dash), laid out in legend rows across `width` px. */
function legendLayout(u, width) {
  const items = [];
  let x = 8, y = 0;
  u.series.forEach((s, i) => {
    if (i === 0 || !s.show) return;
    const label = String(s.label ?? `series ${i}`);
    const w = 26 + textWidth(label) + 16;
    if (x > 8 && x + w > width) { x = 8; y += LEGEND_ROW; }
    items.push({ i, label, x, y, colour: colourOf(s.stroke, u, i), width: s.width ?? 1, dash: s.dash || null });
    x += w;
  });
  return { items, height: items.length ? y + LEGEND_ROW + 8 : 0 };
}

/** The plot area in CSS px: {L, T, W, H}. */
function plotBox(u) {
  const pr = uPlot.pxRatio;
  return { L: u.bbox.left / pr, T: u.bbox.top / pr, W: u.bbox.width / pr, H: u.bbox.height / pr };
}

/**
 * The chart as an SVG document: its title, the axes with the ticks, tick labels, grid lines and
 * axis labels uPlot drew, one <path> per shown series (data-series = its label, data-points =
 * the points drawn; a gap in the data starts a new subpath), the time markers and the legend.
 */
export function plotSvg(u, title) {
  const { L, T, W, H } = plotBox(u);
  const top = title ? TITLE_H : 0;
  const legend = legendLayout(u, u.width);
  const width = u.width, height = top + u.height + legend.height;
  const out = [];
  out.push(`<svg xmlns="http://www.w3.org/2000/svg" width="${width}" height="${height}" viewBox="0 0 ${width} ${height}" font-family="${xmlEsc(FONT)}" font-size="12">`);
  out.push(`<rect width="${width}" height="${height}" fill="#ffffff"/>`);
  if (title) out.push(`<text class="title" x="${num(width / 2)}" y="18" text-anchor="middle" font-size="14" font-weight="bold">${xmlEsc(title)}</text>`);
  out.push(`<g class="chart" transform="translate(0 ${top})">`);
  out.push(`<defs><clipPath id="plot-area"><rect x="${num(L)}" y="${num(T)}" width="${num(W)}" height="${num(H)}"/></clipPath></defs>`);
  // Axes: grid, ticks and tick labels at uPlot's own splits and texts, then the axis label.
  u.axes.forEach((a, i) => {
    if (!a.show || !a._show || !Array.isArray(a._splits)) return;
    const side = a.side, ori = side % 2, dir = side === 0 || side === 3 ? -1 : 1;
    const stroke = colourOf(a.stroke, u, i);
    const g = [`<g class="axis" data-side="${side}" data-scale="${xmlEsc(a.scale)}">`];
    const tickSize = a.ticks?.show === false ? 0 : (a.ticks?.size ?? 10);
    const base = a._pos;
    a._splits.forEach((v, k) => {
      const p = (ori === 0 ? L : T) + u.valToPos(v, a.scale);
      if (!Number.isFinite(p)) return;
      if (a.grid?.show !== false) {
        g.push(ori === 0 ? `<line class="grid" x1="${num(p)}" y1="${num(T)}" x2="${num(p)}" y2="${num(T + H)}" stroke="#000" stroke-opacity="0.07"/>`
          : `<line class="grid" x1="${num(L)}" y1="${num(p)}" x2="${num(L + W)}" y2="${num(p)}" stroke="#000" stroke-opacity="0.07"/>`);
      }
      if (tickSize) {
        g.push(ori === 0 ? `<line class="tick" x1="${num(p)}" y1="${num(base)}" x2="${num(p)}" y2="${num(base + dir * tickSize)}" stroke="#000" stroke-opacity="0.07"/>`
          : `<line class="tick" x1="${num(base)}" y1="${num(p)}" x2="${num(base + dir * tickSize)}" y2="${num(p)}" stroke="#000" stroke-opacity="0.07"/>`);
      }
      const text = a._values?.[k];
      if (text === null || text === undefined || text === '') return;
      const at = base + dir * (tickSize + (a.gap ?? 5));
      if (ori === 0) g.push(`<text class="tick-label" x="${num(p)}" y="${num(at)}" text-anchor="middle" dominant-baseline="${side === 2 ? 'hanging' : 'auto'}" fill="${xmlEsc(stroke)}">${xmlEsc(text)}</text>`);
      else g.push(`<text class="tick-label" x="${num(at)}" y="${num(p)}" text-anchor="${side === 3 ? 'end' : 'start'}" dominant-baseline="middle" fill="${xmlEsc(stroke)}">${xmlEsc(text)}</text>`);
    });
    if (a.label) {
      const lp = a._lpos + (a.labelGap ?? 0) * dir;
      if (ori === 0) g.push(`<text class="axis-label" x="${num(L + W / 2)}" y="${num(lp)}" text-anchor="middle" dominant-baseline="${side === 2 ? 'hanging' : 'auto'}" font-weight="bold" fill="${xmlEsc(stroke)}">${xmlEsc(a.label)}</text>`);
      else g.push(`<text class="axis-label" transform="translate(${num(lp)} ${num(T + H / 2)}) rotate(${side === 3 ? -90 : 90})" text-anchor="middle" dominant-baseline="auto" font-weight="bold" fill="${xmlEsc(stroke)}">${xmlEsc(a.label)}</text>`);
    }
    g.push('</g>');
    out.push(g.join(''));
  });
  out.push(`<rect class="frame" x="${num(L)}" y="${num(T)}" width="${num(W)}" height="${num(H)}" fill="none" stroke="#000" stroke-opacity="0.15"/>`);
  // Series: the data as uPlot maps it (its scales, log or linear), clipped to the plot area.
  const xs = u.data[0] || [];
  out.push('<g class="series" clip-path="url(#plot-area)">');
  u.series.forEach((s, i) => {
    if (i === 0 || !s.show) return;
    const ys = u.data[i] || [];
    const d = [];
    const pts = [];
    let pen = false;
    for (let j = 0; j < xs.length; j++) {
      const y = ys[j];
      const px = L + u.valToPos(xs[j], 'x'), py = T + u.valToPos(y, s.scale);
      if (typeof y !== 'number' || !Number.isFinite(y) || !Number.isFinite(px) || !Number.isFinite(py)) {
        if (!s.spanGaps) pen = false;
        continue;
      }
      d.push(`${pen ? 'L' : 'M'}${num(px)} ${num(py)}`);
      pts.push([px, py]);
      pen = true;
    }
    const colour = colourOf(s.stroke, u, i);
    const dash = Array.isArray(s.dash) && s.dash.length ? ` stroke-dasharray="${s.dash.join(' ')}"` : '';
    out.push(`<path class="series-line" data-series="${xmlEsc(s.label ?? '')}" data-points="${pts.length}" d="${d.join(' ')}" fill="none" stroke="${xmlEsc(colour)}" stroke-width="${s.width ?? 1}"${dash} stroke-linejoin="round"/>`);
    const show = typeof s.points?.show === 'function' ? s.points.show(u, i) : s.points?.show;
    if (show) out.push(`<g class="series-points" fill="${xmlEsc(colour)}">${pts.map(([px, py]) => `<circle cx="${num(px)}" cy="${num(py)}" r="3"/>`).join('')}</g>`);
  });
  out.push('</g>');
  // Time markers (vMarkers): dashed vertical lines with their labels.
  const markers = (u.hooks?.draw || []).flatMap((f) => (Array.isArray(f.markers) ? f.markers : []))
    .filter((m) => typeof m.x === 'number').sort((a, b) => a.x - b.x);
  let prevEnd = -Infinity, row = 0;
  for (const m of markers) {
    const px = L + u.valToPos(m.x, 'x');
    if (!Number.isFinite(px)) continue;
    row = px + 4 < prevEnd ? row + 1 : 0;
    prevEnd = Math.max(row ? prevEnd : -Infinity, px + 4 + textWidth(m.label, 11) + 6);
    out.push(`<g class="marker" data-x="${m.x}"><line x1="${num(px)}" y1="${num(T)}" x2="${num(px)}" y2="${num(T + H)}" stroke="${xmlEsc(m.color || '#6e7781')}" stroke-width="1.5" stroke-dasharray="6 4"/>`
      + `<text x="${num(px + 4)}" y="${num(T + 12 + 13 * row)}" font-size="11" fill="${xmlEsc(m.color || '#57606a')}">${xmlEsc(m.label)}</text></g>`);
  }
  out.push('</g>');
  // Legend: a line in each series' stroke and dash, and its label.
  const ly = top + u.height + 4;
  out.push(`<g class="legend" transform="translate(0 ${ly})">`);
  for (const it of legend.items) {
    const dash = it.dash ? ` stroke-dasharray="${it.dash.join(' ')}"` : '';
    out.push(`<g class="legend-item" data-series="${xmlEsc(it.label)}"><line x1="${num(it.x)}" y1="${it.y + 9}" x2="${num(it.x + 20)}" y2="${it.y + 9}" stroke="${xmlEsc(it.colour)}" stroke-width="${Math.max(2, it.width)}"${dash}/>`
      + `<text x="${num(it.x + 26)}" y="${it.y + 9}" dominant-baseline="middle">${xmlEsc(it.label)}</text></g>`);
  }
  out.push('</g></svg>');
  return out.join('\n');
}

/** The chart as a PNG canvas: white ground, the title, uPlot's canvas (axes, series, markers) and the legend. */
export function plotCanvas(u, title) {
  const pr = uPlot.pxRatio;
  const top = title ? TITLE_H : 0;
  const legend = legendLayout(u, u.width);
  const src = u.ctx.canvas;
  const c = document.createElement('canvas');
  c.width = src.width;
  c.height = Math.round((top + legend.height) * pr) + src.height;
  const ctx = c.getContext('2d');
  ctx.fillStyle = '#ffffff';
  ctx.fillRect(0, 0, c.width, c.height);
  ctx.scale(pr, pr);
  ctx.fillStyle = '#000';
  if (title) {
    ctx.font = `bold 14px ${FONT}`;
    ctx.textAlign = 'center';
    ctx.textBaseline = 'alphabetic';
    ctx.fillText(title, u.width / 2, 18);
  }
  ctx.drawImage(src, 0, top, src.width / pr, src.height / pr);
  const ly = top + src.height / pr + 4;
  ctx.font = `12px ${FONT}`;
  ctx.textAlign = 'left';
  ctx.textBaseline = 'middle';
  for (const it of legend.items) {
    ctx.strokeStyle = it.colour;
    ctx.lineWidth = Math.max(2, it.width);
    ctx.setLineDash(it.dash || []);
    ctx.beginPath();
    ctx.moveTo(it.x, ly + it.y + 9);
    ctx.lineTo(it.x + 20, ly + it.y + 9);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = '#000';
    ctx.fillText(it.label, it.x + 26, ly + it.y + 9);
  }
  return c;
}

function saveBlob(blob, filename) {
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url;
  a.download = filename;
  a.hidden = true;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 30000);
}

/** Saves the chart as `<page>-<name>.png` or `.svg`. */
export function exportPlot(u, format, name, title) {
  const file = `${pageSlug()}-${name}.${format}`;
  if (format === 'svg') {
    saveBlob(new Blob([plotSvg(u, title)], { type: 'image/svg+xml' }), file);
    return Promise.resolve(file);
  }
  return new Promise((resolve, reject) => {
    plotCanvas(u, title).toBlob((b) => {
      if (!b) { reject(new Error('the browser could not encode the PNG')); return; }
      saveBlob(b, file);
      resolve(file);
    }, 'image/png');
  });
}

/** "PNG" and "SVG" download buttons for a chart. */
function exportBar(u, name, title) {
  const bar = document.createElement('div');
  bar.className = 'plot-export';
  bar.dataset.export = name;
  const what = title || name;
  for (const format of ['png', 'svg']) {
    const b = bar.appendChild(document.createElement('button'));
    b.type = 'button';
    b.textContent = format.toUpperCase();
    b.dataset.format = format;
    b.setAttribute('aria-label', `${format.toUpperCase()}: download the plot “${what}”`);
    b.title = `Download this plot as ${format === 'png' ? 'a PNG image' : 'an SVG (vector) file'}`;
    b.addEventListener('click', () => {
      exportPlot(u, format, name, title).catch((e) => console.error(e));
    });
  }
  return bar;
}

/**
 * Draws vertical marker lines at x values (in x-scale units) with labels: [{x, label, color?}].
 * The array is read at every draw, so a caller may change its contents and redraw.
 * The draw hook carries the array as `.markers`, so that an SVG export draws the same lines.
 */
export function vMarkers(markers) {
  const draw = (u) => {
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
  };
  draw.markers = markers;
  return { draw: [draw] };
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
      x: d.t, xLabel: 't (s)', title: 'Energies', exportName: 'energies',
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
    x: d.t, xLabel: 't (s)', title: 'Kinetic / internal energy (quasi-static below 10 %)', height: 200, exportName: 'energy-ratio',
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
    x: d.t_s || [], xLabel: 't (s)', series, title: 'Transverse colon deformation and insertion force', exportName: 'deformation',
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
