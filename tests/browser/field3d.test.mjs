// The 3D player's fields (web_static/js/field3d.js) against closed forms: principal stretches of
// a homogeneously deformed triangle (Bonet & Wood, Nonlinear Continuum Mechanics, §3.3: the
// stretches are the square roots of the eigenvalues of C = FᵀF), areal stretch det F, distance
// to a segment, and the colour bar's ticks. Runs in Node, no browser (argv[2] is ignored).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { triangleStretches, stretchField, displacementField, contactMask, scaledPositions, niceTicks, fieldRange } from '../../web_static/js/field3d.js';

const close = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a} != ${b}`);
/** Applies the 3x3 matrix F (rows) to point p. */
const apply = (F, p) => F.map((r) => r[0] * p[0] + r[1] * p[1] + r[2] * p[2]);
// A distorted reference triangle out of the coordinate planes (mm).
const X = [[1, 2, 0.5], [9, 3, 1.5], [4, 8, -1]];

test('uniaxial, equibiaxial and rotated stretches of a triangle', () => {
  // A triangle in the x-y plane, F = diag(1.2, 1, 1): λ = (1.2, 1).
  const T = [[0, 0, 0], [3, 0, 0], [1, 2, 0]];
  const [a, b] = triangleStretches(...T, ...T.map((p) => apply([[1.2, 0, 0], [0, 1, 0], [0, 0, 1]], p)));
  close(a, 1.2, 1e-12, 'uniaxial λmax');
  close(b, 1.0, 1e-12, 'uniaxial λmin');
  const [c, d] = triangleStretches(...T, ...T.map((p) => apply([[1.1, 0, 0], [0, 1.1, 0], [0, 0, 1]], p)));
  close(c, 1.1, 1e-12, 'equibiaxial λ1');
  close(d, 1.1, 1e-12, 'equibiaxial λ2');
  // A rigid rotation of the distorted triangle (30° about z, then 50° about x): λ = (1, 1).
  const cz = Math.cos(Math.PI / 6), sz = Math.sin(Math.PI / 6), cx = Math.cos(0.87), sx = Math.sin(0.87);
  const R = (p) => apply([[1, 0, 0], [0, cx, -sx], [0, sx, cx]], apply([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]], p));
  const [e, f] = triangleStretches(...X, ...X.map(R));
  close(e, 1, 1e-12, 'rotation λmax');
  close(f, 1, 1e-12, 'rotation λmin');
});

test('simple shear in the triangle plane: λ² are the eigenvalues of C = [[1, γ], [γ, 1 + γ²]]', () => {
  const g = 0.4;
  const T = [[0, 0, 0], [2, 0, 0], [0.5, 1.5, 0]];
  const [a, b] = triangleStretches(...T, ...T.map((p) => apply([[1, g, 0], [0, 1, 0], [0, 0, 1]], p)));
  const tr = 2 + g * g;
  const l1 = Math.sqrt(tr / 2 + Math.sqrt(tr * tr / 4 - 1)), l2 = Math.sqrt(tr / 2 - Math.sqrt(tr * tr / 4 - 1));
  close(a, l1, 1e-12, 'shear λmax');
  close(b, l2, 1e-12, 'shear λmin');
  close(a * b, 1, 1e-12, 'shear keeps the area');
});

test('per-node stretch and areal stretch of a stretched two-triangle square', () => {
  const ref = [0, 0, 0, 10, 0, 0, 0, 10, 0, 10, 10, 0];
  const tri = [0, 1, 2, 1, 3, 2];
  const cur = ref.map((v, i) => (i % 3 === 0 ? 1.25 * v : i % 3 === 1 ? 1.1 * v : v));
  for (const s of stretchField(ref, cur, tri, 'stretch')) close(s, 1.25, 1e-6, 'λmax per node');
  for (const s of stretchField(ref, cur, tri, 'area')) close(s, 1.25 * 1.1, 1e-6, 'A/A0 per node');
  const d = displacementField(ref, cur);
  close(d[3], Math.hypot(2.5, 1), 1e-6, 'displacement of node 3');
  const k3 = scaledPositions(ref, cur, 3);
  close(k3[9], 10 + 3 * 2.5, 1e-6, 'scaled x of node 3');
  assert.deepEqual(fieldRange([3, -1, 2]), [-1, 3]);
});

test('contact mask: nodes within the reach of the scope axis, and only those', () => {
  // Scope axis from (0,0,0) to (0,0,100) mm; nodes at radial distance 4.9 and 5.1, 4.9 and 5.1
  // beyond its far end, and 4.99 / 5.001 from its near end point (3, 4, ∓…).
  const colon = [4.9, 0, 50, 0, 5.1, 50, 0, 0, 104.9, 0, 0, 105.1, 2.99, 3.99, -0.1, 3, 4, -0.1];
  const { mask, count } = contactMask(colon, [0, 0, 0, 0, 0, 100], [0, 1], 5);
  assert.deepEqual([...mask], [1, 0, 1, 0, 1, 0]);
  assert.equal(count, 3);
});

test('colour-bar ticks are round and cover the range', () => {
  assert.deepEqual(niceTicks(0, 23.18, 5), [0, 5, 10, 15, 20]);
  assert.deepEqual(niceTicks(1, 1.32, 5), [1, 1.1, 1.2, 1.3]);
  assert.deepEqual(niceTicks(2, 2, 5), [2]);
});
