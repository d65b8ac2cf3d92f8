// Pose features shared by the localization answer, the tracking replay and pose picking:
// the pose arrow (shaft, head, dot and name) and the 3-σ uncertainty ellipse.

import Feature from 'ol/Feature.js';
import LineString from 'ol/geom/LineString.js';
import Polygon from 'ol/geom/Polygon.js';
import Point from 'ol/geom/Point.js';
import { Style, Fill, Stroke, Text, Circle as CircleStyle } from 'ol/style.js';
import { POSE_COLORS, UNCERTAINTY_COLORS } from '../../util/colors.js';

/** The answer's pose (refined when the server refined it). */
export function answerPose(result) {
  return { x: result.x, y: result.y, theta: result.theta };
}

/** A pose arrow with its dot and name (`kind`: estimate | ground_truth | start | global). */
export function poseFeatures(pose, kind) {
  const color = POSE_COLORS[kind];
  const len = 0.7;
  const { x, y, theta } = pose;
  const c = Math.cos(theta);
  const s = Math.sin(theta);
  const tip = [x + len * c, y + len * s];
  const back = [x + (len - 0.25) * c, y + (len - 0.25) * s];
  const n = [-s * 0.14, c * 0.14];
  const shaft = new Feature({ geometry: new LineString([[x, y], back]) });
  const head = new Feature({ geometry: new Polygon([[tip, [back[0] + n[0], back[1] + n[1]], [back[0] - n[0], back[1] - n[1]], tip]]) });
  const dot = new Feature({ geometry: new Point([x, y]) });
  const outline = new Stroke({ color: '#ffffff', width: 6 });
  shaft.setStyle([new Style({ stroke: outline, zIndex: 10 }), new Style({ stroke: new Stroke({ color, width: 3.5 }), zIndex: 11 })]);
  head.setStyle(new Style({ fill: new Fill({ color }), stroke: new Stroke({ color: '#ffffff', width: 1.5 }), zIndex: 12 }));
  dot.setStyle(
    new Style({
      image: new CircleStyle({ radius: 6, fill: new Fill({ color }), stroke: new Stroke({ color: '#ffffff', width: 2 }) }),
      text: new Text({
        text: { estimate: 'estimate', start: 'start' }[kind] ?? 'ground truth',
        offsetY: kind === 'estimate' ? -16 : kind === 'start' ? 30 : 16,
        font: 'bold 12px system-ui, sans-serif',
        fill: new Fill({ color }),
        stroke: new Stroke({ color: '#ffffff', width: 3 }),
      }),
      zIndex: 13,
    }),
  );
  for (const f of [shaft, head, dot]) f.set('kind', kind);
  return [shaft, head, dot];
}

/** The 3-σ ellipse (x–y marginal of a covariance) of an answer or a tracking step, or null. */
export function ellipseFeature(result) {
  const e = result.ellipse;
  if (!e || !Number.isFinite(e.semi_major_m) || !Number.isFinite(e.semi_minor_m)) return null;
  const ring = ellipseRing(answerPose(result), e);
  const color = result.ambiguous ? UNCERTAINTY_COLORS.ambiguous : UNCERTAINTY_COLORS.ellipse;
  const f = new Feature({ geometry: new Polygon([ring]) });
  f.setProperties({ kind: 'uncertainty', semi_major_m: e.semi_major_m, semi_minor_m: e.semi_minor_m, ambiguous: !!result.ambiguous });
  f.setStyle(
    new Style({
      fill: new Fill({ color: result.ambiguous ? 'rgba(234,88,12,0.10)' : 'rgba(37,99,235,0.10)' }),
      stroke: new Stroke({ color, width: 2, lineDash: result.ambiguous ? [6, 4] : undefined }),
      zIndex: 8,
    }),
  );
  return f;
}

/** A closed ring of points on the ellipse `e` ({semi_major_m, semi_minor_m, angle_rad}) around `c`. */
export function ellipseRing(c, e, n = 64) {
  const cos = Math.cos(e.angle_rad);
  const sin = Math.sin(e.angle_rad);
  const ring = [];
  for (let k = 0; k <= n; k++) {
    const t = (2 * Math.PI * k) / n;
    const u = e.semi_major_m * Math.cos(t);
    const v = e.semi_minor_m * Math.sin(t);
    ring.push([c.x + cos * u - sin * v, c.y + sin * u + cos * v]);
  }
  return ring;
}
