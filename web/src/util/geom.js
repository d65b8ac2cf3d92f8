// Plane geometry of the editor's shape tools, on plain coordinate arrays in map metres
// (x right, y up): the rotated rectangle from three clicks, the oriented bounding box
// (a footprint's length, width and direction), square-up and the split of a gondola into
// its two faces. Rings may be open or closed; results are open rings, counter-clockwise.

const EPS = 1e-9;

/** A ring without its closing vertex. */
export function openRing(ring) {
  const n = ring.length;
  if (n > 1 && ring[0][0] === ring[n - 1][0] && ring[0][1] === ring[n - 1][1]) return ring.slice(0, -1);
  return ring.slice();
}

/** Signed area (positive counter-clockwise). */
export function signedArea(ring) {
  const r = openRing(ring);
  let a = 0;
  for (let i = 0; i < r.length; i++) {
    const [x0, y0] = r[i];
    const [x1, y1] = r[(i + 1) % r.length];
    a += x0 * y1 - x1 * y0;
  }
  return a / 2;
}

const ccw = (ring) => (signedArea(ring) < 0 ? ring.slice().reverse() : ring);

/**
 * The rectangle with one side from `a` to `b` and the opposite side through `c` (the
 * rotated-rectangle tool: two clicks along a gondola, one across). Null while degenerate.
 */
export function rectangleFrom3(a, b, c) {
  const dx = b[0] - a[0];
  const dy = b[1] - a[1];
  const len = Math.hypot(dx, dy);
  if (len < EPS) return null;
  const nx = -dy / len;
  const ny = dx / len;
  const w = (c[0] - a[0]) * nx + (c[1] - a[1]) * ny;
  if (Math.abs(w) < EPS) return null;
  return ccw([a, b, [b[0] + nx * w, b[1] + ny * w], [a[0] + nx * w, a[1] + ny * w]]);
}

/** Convex hull (Andrew's monotone chain), counter-clockwise. */
export function convexHull(points) {
  const p = [...points].sort((u, v) => u[0] - v[0] || u[1] - v[1]);
  if (p.length < 3) return p;
  const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const lower = [];
  for (const q of p) {
    while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) lower.pop();
    lower.push(q);
  }
  const upper = [];
  for (let i = p.length - 1; i >= 0; i--) {
    const q = p[i];
    while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], q) <= 0) upper.pop();
    upper.push(q);
  }
  return lower.slice(0, -1).concat(upper.slice(0, -1));
}

/** The extents of `points` along the direction `theta` (u0…u1) and across it (v0…v1). */
function extentsAlong(points, theta) {
  const c = Math.cos(theta);
  const s = Math.sin(theta);
  let [u0, u1, v0, v1] = [Infinity, -Infinity, Infinity, -Infinity];
  for (const [x, y] of points) {
    const u = x * c + y * s;
    const v = -x * s + y * c;
    u0 = Math.min(u0, u);
    u1 = Math.max(u1, u);
    v0 = Math.min(v0, v);
    v1 = Math.max(v1, v);
  }
  return { u0, u1, v0, v1 };
}

/**
 * The minimum-area rectangle around `points` (one of its sides lies along a hull edge):
 * {center, angle (of the long side, radians in (-π/2, π/2]), length, width, corners}.
 */
export function orientedBox(points) {
  const hull = convexHull(points);
  let best = null;
  const n = hull.length;
  for (let i = 0; i < Math.max(n, 1); i++) {
    const a = hull[i];
    const b = hull[(i + 1) % n] || a;
    let theta = Math.atan2(b[1] - a[1], b[0] - a[0]);
    if (n < 2) theta = 0;
    const { u0, u1, v0, v1 } = extentsAlong(hull, theta);
    const area = (u1 - u0) * (v1 - v0);
    if (!best || area < best.area - EPS) best = { area, theta, u0, u1, v0, v1 };
  }
  let theta = best.theta;
  // The long side gives the direction.
  if (best.v1 - best.v0 > best.u1 - best.u0) theta += Math.PI / 2;
  while (theta <= -Math.PI / 2) theta += Math.PI;
  while (theta > Math.PI / 2) theta -= Math.PI;
  // The extents in the final frame, computed afresh (exact, whatever the turn above did).
  const { u0, u1, v0, v1 } = extentsAlong(hull, theta);
  const c = Math.cos(theta);
  const s = Math.sin(theta);
  const toXY = (u, v) => [u * c - v * s, u * s + v * c];
  const uc = (u0 + u1) / 2;
  const vc = (v0 + v1) / 2;
  return {
    center: toXY(uc, vc),
    angle: theta,
    length: u1 - u0,
    width: v1 - v0,
    corners: [toXY(u0, v0), toXY(u1, v0), toXY(u1, v1), toXY(u0, v1)],
  };
}

/**
 * Square up a ring: every edge becomes parallel or perpendicular to the ring's main
 * direction (the length-weighted mean of its edge directions modulo 90°), consecutive edges
 * of one direction merge, and the corners are where the fitted lines meet. Throws when the
 * result would not be a polygon (e.g. a triangle).
 */
export function squareUp(ring) {
  const r = openRing(ring);
  if (r.length < 3) throw new Error('a footprint needs at least 3 vertices');
  // Main direction: average of 4θ on the unit circle, weighted by edge length.
  let sx = 0;
  let sy = 0;
  for (let i = 0; i < r.length; i++) {
    const [x0, y0] = r[i];
    const [x1, y1] = r[(i + 1) % r.length];
    const len = Math.hypot(x1 - x0, y1 - y0);
    const t = Math.atan2(y1 - y0, x1 - x0);
    sx += len * Math.cos(4 * t);
    sy += len * Math.sin(4 * t);
  }
  const theta = Math.atan2(sy, sx) / 4;
  const c = Math.cos(theta);
  const s = Math.sin(theta);
  const local = r.map(([x, y]) => [x * c + y * s, -x * s + y * c]);
  // Classify each edge as along u (0) or along v (1); fit its line as the mean coordinate.
  const edges = [];
  for (let i = 0; i < local.length; i++) {
    const a = local[i];
    const b = local[(i + 1) % local.length];
    const du = Math.abs(b[0] - a[0]);
    const dv = Math.abs(b[1] - a[1]);
    if (du < EPS && dv < EPS) continue;
    const kind = du >= dv ? 0 : 1;
    const len = Math.hypot(du, dv);
    const value = kind === 0 ? (a[1] + b[1]) / 2 : (a[0] + b[0]) / 2;
    const last = edges[edges.length - 1];
    if (last && last.kind === kind) {
      last.value = (last.value * last.len + value * len) / (last.len + len);
      last.len += len;
    } else edges.push({ kind, value, len });
  }
  if (edges.length > 1 && edges[0].kind === edges[edges.length - 1].kind) {
    const last = edges.pop();
    edges[0].value = (edges[0].value * edges[0].len + last.value * last.len) / (edges[0].len + last.len);
    edges[0].len += last.len;
  }
  if (edges.length < 4 || edges.length % 2) throw new Error('this shape cannot be squared up (it needs right-angled corners)');
  const out = [];
  for (let i = 0; i < edges.length; i++) {
    const e0 = edges[i];
    const e1 = edges[(i + 1) % edges.length];
    const [u, v] = e0.kind === 0 ? [e1.value, e0.value] : [e0.value, e1.value];
    out.push([u * c - v * s, u * s + v * c]);
  }
  return ccw(out);
}

/** The part of ring `r` where (p − o)·n ≥ 0 (Sutherland–Hodgman against one half-plane). */
function clipHalfPlane(r, o, n) {
  const side = (p) => (p[0] - o[0]) * n[0] + (p[1] - o[1]) * n[1];
  const out = [];
  for (let i = 0; i < r.length; i++) {
    const a = r[i];
    const b = r[(i + 1) % r.length];
    const sa = side(a);
    const sb = side(b);
    if (sa >= 0) out.push(a);
    if ((sa >= 0) !== (sb >= 0)) {
      const t = sa / (sa - sb);
      out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
    }
  }
  return out;
}

/**
 * Split a footprint lengthwise along the middle of its oriented box: the two faces of a
 * gondola. Returns [left, right] as seen looking along its direction (for a gondola along
 * x: [north, south]).
 */
export function splitFaces(ring) {
  const r = openRing(ring);
  const box = orientedBox(r);
  const n = [-Math.sin(box.angle), Math.cos(box.angle)];
  const left = clipHalfPlane(r, box.center, n);
  const right = clipHalfPlane(r, box.center, [-n[0], -n[1]]);
  if (left.length < 3 || right.length < 3 || Math.abs(signedArea(left)) < EPS || Math.abs(signedArea(right)) < EPS)
    throw new Error('this footprint cannot be split');
  return [ccw(left), ccw(right)];
}

/** "2.40 m × 0.90 m · 2.16 m² · 30°" for a ring, as shown while drawing and selected. */
export function describeRing(ring) {
  const r = openRing(ring);
  if (r.length < 2) return '';
  const box = orientedBox(r);
  const area = Math.abs(signedArea(r));
  const deg = Math.round((box.angle * 180) / Math.PI);
  return `${box.length.toFixed(2)} m × ${box.width.toFixed(2)} m · ${area.toFixed(2)} m² · ${deg}°`;
}
