// The shape tools' plane geometry (src/util/geom.js), without a browser.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { rectangleFrom3, orientedBox, squareUp, splitFaces, signedArea, describeRing } from '../src/util/geom.js';

const near = (a, b, tol = 1e-9) => Math.abs(a - b) <= tol;
const rot = ([x, y], t) => [x * Math.cos(t) - y * Math.sin(t), x * Math.sin(t) + y * Math.cos(t)];

test('a rectangle from three clicks is counter-clockwise with right angles, either side', () => {
  for (const c of [[1, 2], [1, -2]]) {
    const r = rectangleFrom3([0, 0], [4, 0], c);
    assert.ok(signedArea(r) > 0);
    assert.ok(near(Math.abs(signedArea(r)), 8));
  }
  assert.equal(rectangleFrom3([0, 0], [0, 0], [1, 1]), null);
  assert.equal(rectangleFrom3([0, 0], [2, 0], [5, 0]), null, 'no width');
});

test('the oriented box finds the direction and size of a rotated gondola', () => {
  const t = 0.6;
  const ring = [[0, 0], [3, 0], [3, 0.8], [0, 0.8]].map((p) => rot(p, t));
  const b = orientedBox(ring);
  assert.ok(near(b.length, 3) && near(b.width, 0.8));
  assert.ok(near(b.angle, t));
  assert.match(describeRing(ring), /^3\.00 m × 0\.80 m · 2\.40 m² · 34°$/);
});

test('square up keeps an L-shape an L-shape with right angles, along its main direction', () => {
  const t = 0.3;
  const l = [[0, 0], [4, 0.05], [4.02, 1], [1, 1.03], [0.98, 3], [-0.03, 3]].map((p) => rot(p, t));
  const sq = squareUp(l);
  assert.equal(sq.length, 6);
  for (let i = 0; i < sq.length; i++) {
    const [a, b, c] = [sq[i], sq[(i + 1) % 6], sq[(i + 2) % 6]];
    const dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1]);
    assert.ok(Math.abs(dot) < 1e-9, `corner ${i}`);
  }
  const e = Math.atan2(sq[1][1] - sq[0][1], sq[1][0] - sq[0][0]);
  assert.ok(Math.abs(Math.sin(2 * (e - t))) < 0.02, `direction kept: ${e} vs ${t}`);
  assert.throws(() => squareUp([[0, 0], [1, 0], [0, 1]]), /cannot be squared up/);
});

test('splitting a gondola gives two faces of half its width, covering it', () => {
  const t = -1.1;
  const ring = [[0, 0], [5, 0], [5, 1], [0, 1]].map((p) => rot(p, t));
  const [a, b] = splitFaces(ring);
  assert.ok(near(signedArea(a), 2.5) && near(signedArea(b), 2.5));
  for (const face of [a, b]) {
    const box = orientedBox(face);
    assert.ok(near(box.length, 5) && near(box.width, 0.5));
  }
});
