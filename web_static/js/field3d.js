// Per-node fields of the 3D player, computed from node positions alone (no WebGL, no DOM), so
// that they can be checked in Node against closed forms (tests/browser/field3d.test.mjs).
// Positions: flat Float32Array/Array [x0,y0,z0,x1,...] in mm; triangles: flat node indices.

/** Displacement magnitude |x − X| per node (mm). */
export function displacementField(ref, cur) {
  const n = Math.min(ref.length, cur.length) / 3;
  const d = new Float32Array(n);
  for (let i = 0; i < n; i++) {
    const dx = cur[3 * i] - ref[3 * i], dy = cur[3 * i + 1] - ref[3 * i + 1], dz = cur[3 * i + 2] - ref[3 * i + 2];
    d[i] = Math.hypot(dx, dy, dz);
  }
  return d;
}

/**
 * Principal in-plane stretches of one triangle: with the reference edge vectors E1, E2 and the
 * current e1, e2, the Gram matrices G = [Ei·Ej] and g = [ei·ej] give C = G⁻¹g in the reference
 * basis, whose eigenvalues are λ1², λ2² (Bonet & Wood, Nonlinear Continuum Mechanics, §3.3).
 * Returns [λmax, λmin]; [1, 1] for a degenerate reference triangle.
 */
export function triangleStretches(X0, X1, X2, x0, x1, x2) {
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const E1 = sub(X1, X0), E2 = sub(X2, X0), e1 = sub(x1, x0), e2 = sub(x2, x0);
  const G11 = dot(E1, E1), G12 = dot(E1, E2), G22 = dot(E2, E2);
  const g11 = dot(e1, e1), g12 = dot(e1, e2), g22 = dot(e2, e2);
  const detG = G11 * G22 - G12 * G12;
  if (!(detG > 1e-30 * (G11 * G22 || 1))) return [1, 1];
  // C = G⁻¹ g; trace and determinant give the two eigenvalues.
  const i11 = G22 / detG, i12 = -G12 / detG, i22 = G11 / detG;
  const c11 = i11 * g11 + i12 * g12, c12 = i11 * g12 + i12 * g22;
  const c21 = i12 * g11 + i22 * g12, c22 = i12 * g12 + i22 * g22;
  // tr²/4 − det written as ((c11 − c22)/2)² + c12 c21: no cancellation at equal stretches.
  const tr = c11 + c22, h = (c11 - c22) / 2;
  const disc = Math.sqrt(Math.max(0, h * h + c12 * c21));
  const l1 = Math.sqrt(Math.max(0, tr / 2 + disc)), l2 = Math.sqrt(Math.max(0, tr / 2 - disc));
  return [l1, l2];
}

/**
 * Wall stretch per node, the mean over the node's triangles of the triangle's
 * `kind`: 'stretch' the largest principal stretch λmax, 'area' the areal stretch λ1·λ2 (A/A0).
 * Nodes in no triangle get 1.
 */
export function stretchField(ref, cur, tri, kind = 'stretch') {
  const n = ref.length / 3;
  const sum = new Float64Array(n), cnt = new Uint16Array(n);
  const P = (a, i) => [a[3 * i], a[3 * i + 1], a[3 * i + 2]];
  for (let t = 0; t + 2 < tri.length; t += 3) {
    const a = tri[t], b = tri[t + 1], c = tri[t + 2];
    const [l1, l2] = triangleStretches(P(ref, a), P(ref, b), P(ref, c), P(cur, a), P(cur, b), P(cur, c));
    const v = kind === 'area' ? l1 * l2 : l1;
    for (const k of [a, b, c]) { sum[k] += v; cnt[k]++; }
  }
  const out = new Float32Array(n);
  for (let i = 0; i < n; i++) out[i] = cnt[i] ? sum[i] / cnt[i] : 1;
  return out;
}

/** Squared distance from point p to segment ab (all [x,y,z]). */
function segDist2(px, py, pz, ax, ay, az, bx, by, bz) {
  const ux = bx - ax, uy = by - ay, uz = bz - az;
  const L = ux * ux + uy * uy + uz * uz;
  let s = L > 0 ? ((px - ax) * ux + (py - ay) * uy + (pz - az) * uz) / L : 0;
  s = Math.max(0, Math.min(1, s));
  const dx = px - (ax + s * ux), dy = py - (ay + s * uy), dz = pz - (az + s * uz);
  return dx * dx + dy * dy + dz * dz;
}

/**
 * Colon nodes in contact: distance from the node to the scope's centre line at most `reachMm`
 * (the contact law's r + t/2, docs/solver.md "Contact", plus a tolerance). Returns a Uint8Array
 * mask (1 = in contact) and the count. Each segment is tested only against nodes inside its
 * bounding box grown by the reach.
 */
export function contactMask(colon, scope, seg, reachMm) {
  const n = colon.length / 3;
  const mask = new Uint8Array(n);
  const r2 = reachMm * reachMm;
  let count = 0;
  for (let s = 0; s + 1 < seg.length; s += 2) {
    const a = seg[s], b = seg[s + 1];
    const ax = scope[3 * a], ay = scope[3 * a + 1], az = scope[3 * a + 2];
    const bx = scope[3 * b], by = scope[3 * b + 1], bz = scope[3 * b + 2];
    const lo = [Math.min(ax, bx) - reachMm, Math.min(ay, by) - reachMm, Math.min(az, bz) - reachMm];
    const hi = [Math.max(ax, bx) + reachMm, Math.max(ay, by) + reachMm, Math.max(az, bz) + reachMm];
    for (let i = 0; i < n; i++) {
      if (mask[i]) continue;
      const x = colon[3 * i], y = colon[3 * i + 1], z = colon[3 * i + 2];
      if (x < lo[0] || x > hi[0] || y < lo[1] || y > hi[1] || z < lo[2] || z > hi[2]) continue;
      if (segDist2(x, y, z, ax, ay, az, bx, by, bz) <= r2) { mask[i] = 1; count++; }
    }
  }
  return { mask, count };
}

/** Node positions drawn with the displacement scaled by k: X + k (x − X). */
export function scaledPositions(ref, cur, k) {
  const out = new Float32Array(ref.length);
  for (let i = 0; i < ref.length; i++) out[i] = ref[i] + k * (cur[i] - ref[i]);
  return out;
}

/** [min, max] of a field; [0, 0] when empty. */
export function fieldRange(v) {
  if (!v.length) return [0, 0];
  let lo = Infinity, hi = -Infinity;
  for (const x of v) { if (x < lo) lo = x; if (x > hi) hi = x; }
  return [lo, hi];
}

/** About `n` round tick values inside [lo, hi] (steps of 1, 2 or 5 × 10^k). */
export function niceTicks(lo, hi, n = 5) {
  if (!(hi > lo)) return [lo];
  const raw = (hi - lo) / Math.max(1, n - 1);
  const p = 10 ** Math.floor(Math.log10(raw));
  // The step of 1, 2, 5 or 10 × p whose tick count is nearest to n.
  const count = (s) => Math.abs((hi - lo) / s + 1 - n);
  const step = [1, 2, 5, 10].map((m) => m * p).reduce((a, b) => (count(b) < count(a) ? b : a));
  const out = [];
  for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-9; v += step) out.push(Number(v.toPrecision(12)));
  return out;
}
