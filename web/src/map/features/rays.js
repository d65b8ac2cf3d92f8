// The rays of a localization answer: per camera, from the pose to what each bearing hits.
// Label rays are coloured by whether the camera recognized the label they hit; extent
// rays by whether what they hit agrees with where in the image the camera saw it.

import Feature from 'ol/Feature.js';
import LineString from 'ol/geom/LineString.js';
import { Style, Stroke } from 'ol/style.js';
import { RAY_COLORS, EXTENT_RAY_COLORS } from '../../util/colors.js';

/** The colour of an extent ray that is not picked out while others are. */
const DIMMED = 'rgba(156, 163, 175, 0.25)';

/** match | miss | excluded | none for one ray, given the per-camera result. */
export function rayStatus(ray, cameras) {
  if (ray.hit?.kind !== 'footprint' || !ray.label) return 'none';
  const cam = cameras?.[ray.camera] || {};
  if ((cam.excluded || []).includes(ray.label)) return 'excluded';
  return (cam.recognized || []).includes(ray.label) ? 'match' : 'miss';
}

/** agree | contradict | silent for one extent ray (its `agreement`: +1, −1, 0). */
export function extentRayStatus(ray) {
  return ray.agreement > 0 ? 'agree' : ray.agreement < 0 ? 'contradict' : 'silent';
}

/** A label ray, coloured by its status (`cameras`: the answer's per-camera result). */
export function rayFeature(ray, cameras) {
  const status = rayStatus(ray, cameras);
  const f = new Feature({ geometry: new LineString([ray.from, ray.to]) });
  f.setProperties({ kind: 'ray', status, camera: ray.camera, label: ray.label ?? null });
  f.setStyle(
    new Style({
      stroke: new Stroke({ color: RAY_COLORS[status], width: status === 'none' ? 1 : 1.8, lineDash: status === 'none' ? [4, 4] : undefined }),
    }),
  );
  return f;
}

/** An extent ray, coloured by agreement, knowing which extents (`expected`) it falls in. */
export function extentRayFeature(ray) {
  const status = extentRayStatus(ray);
  const f = new Feature({ geometry: new LineString([ray.from, ray.to]) });
  f.setProperties({ kind: 'extent-ray', status, camera: ray.camera, u: ray.u, label: ray.label ?? null, expected: ray.expected || [] });
  f.setStyle(
    new Style({
      stroke: new Stroke({ color: EXTENT_RAY_COLORS[status], width: status === 'silent' ? 1 : 1.8, lineDash: status === 'silent' ? [3, 4] : undefined }),
    }),
  );
  return f;
}

/**
 * Restyle an extent-ray feature: picked out (`camera` and `label` given, and the ray falls in
 * that camera's extent of that label), dimmed (given, but not this ray), or as drawn
 * (`camera` null).
 */
export function highlightExtentRay(f, camera, label) {
  const status = f.get('status');
  const on = camera === null || (f.get('camera') === camera && f.get('expected').includes(label));
  f.set('highlighted', camera !== null && on);
  const color = on ? EXTENT_RAY_COLORS[status] : DIMMED;
  const width = camera !== null && on ? 3.5 : status === 'silent' ? 1 : 1.8;
  f.setStyle(new Style({ stroke: new Stroke({ color, width, lineDash: status === 'silent' && !(camera !== null && on) ? [3, 4] : undefined }) }));
}
