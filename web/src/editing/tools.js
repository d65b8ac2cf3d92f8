// The shape tools' drawing: the hint shown for each tool, the Draw interaction of a drawing
// tool (rectangle, rotated rectangle, polygon), and the live size of the shape being drawn.

import Draw, { createBox } from 'ol/interaction/Draw.js';
import Polygon from 'ol/geom/Polygon.js';
import { primaryAction } from 'ol/events/condition.js';
import { Style, Fill, Stroke, Circle as CircleStyle } from 'ol/style.js';
import { rectangleFrom3, describeRing, openRing } from '../util/geom.js';
import { guarded, TOUCH } from './gestures.js';


export const TOOL_HINTS = {
  select:
    'Click to select (Shift+click or Shift+drag: several). Drag a vertex, an edge (new vertex) or the inside (move); Alt+click or double-click deletes a vertex; right-click for more.',
  rectangle: 'Click one corner, then the opposite corner. Esc cancels.',
  rotated: 'Click one end of a long side, then its other end (along the gondola), then a point on the opposite side. Esc cancels.',
  polygon: 'Click each vertex; double-click or click the first vertex to finish. Backspace removes the last vertex, Esc cancels.',
  multi: 'Selection mode: tap footprints to add or remove them; drag to select every footprint in a box.',
};

const drawStyle = new Style({
  fill: new Fill({ color: 'rgba(37, 99, 235, 0.15)' }),
  stroke: new Stroke({ color: '#2563eb', width: 2, lineDash: [6, 4] }),
  image: new CircleStyle({ radius: TOUCH ? 9 : 5, fill: new Fill({ color: '#2563eb' }), stroke: new Stroke({ color: '#fff', width: 1.5 }) }),
});

/**
 * The Draw interaction of a drawing tool (rectangle | rotated | polygon), guarded against
 * two-finger gestures (`gesture`: the editor's).
 */
export function drawInteraction(tool, gesture) {
  const rotated = tool === 'rotated';
  return new (guarded(Draw, gesture))({
    source: null,
    type: tool === 'rectangle' ? 'Circle' : 'Polygon',
    geometryFunction: tool === 'rectangle' ? createBox() : rotated ? rotatedRectangle : undefined,
    maxPoints: rotated ? 3 : undefined,
    style: drawStyle,
    stopClick: true,
    condition: (e) => !gesture.multi && primaryAction(e),
  });
}

/** Draw's geometry function of the rotated-rectangle tool (three clicks). */
function rotatedRectangle(coordinates, geometry) {
  const pts = coordinates[0];
  let ring;
  if (pts.length >= 3) ring = rectangleFrom3(pts[0], pts[1], pts[2]);
  if (!ring) ring = pts.length >= 2 ? [pts[0], pts[1]] : [pts[0], pts[0]];
  const closed = [...ring, ring[0]];
  if (!geometry) geometry = new Polygon([closed]);
  else geometry.setCoordinates([closed]);
  return geometry;
}

/**
 * The live size of the shape being drawn with `tool` (length × width, area, direction; the
 * edge being drawn for polygons), or null while it has fewer than two distinct points.
 */
export function sketchText(geom, tool) {
  const ring = geom ? openRing(geom.getCoordinates()[0] || []) : [];
  const distinct = ring.filter((p, i) => i === 0 || p[0] !== ring[i - 1][0] || p[1] !== ring[i - 1][1]);
  if (!geom || distinct.length < 2) return null;
  let text = describeRing(distinct);
  if (tool === 'polygon' || (tool === 'rotated' && distinct.length === 2)) {
    // The edge being drawn.
    const a = distinct[distinct.length - 2];
    const b = distinct[distinct.length - 1];
    text = `edge ${Math.hypot(b[0] - a[0], b[1] - a[1]).toFixed(2)} m` + (distinct.length > 2 ? ` · ${text}` : '');
  }
  return text;
}
