// A localization answer on the map (the heatmap is its own layer): the rays of the kind
// chosen, the modes among the best hypotheses, the 3-σ ellipse, the ground truth, the
// global step before refinement and the estimate.

import VectorLayer from 'ol/layer/Vector.js';
import VectorSource from 'ol/source/Vector.js';
import Feature from 'ol/Feature.js';
import Point from 'ol/geom/Point.js';
import { Style, Fill, Stroke, Text, Circle as CircleStyle } from 'ol/style.js';
import { POSE_COLORS, UNCERTAINTY_COLORS } from '../../util/colors.js';
import { answerPose, ellipseFeature, poseFeatures } from '../features/poses.js';
import { extentRayFeature, highlightExtentRay, rayFeature } from '../features/rays.js';

export class ResultLayer {
  constructor() {
    this.source = new VectorSource();
    this.layer = new VectorLayer({ source: this.source });
  }

  clear() {
    this.source.clear();
  }

  /**
   * Draw a localization result: rays (from `rayKind`: estimate | ground_truth |
   * extents_estimate | extents_ground_truth | none) coloured by whether their hit label was
   * recognized (extent rays: whether it agrees with where the camera saw it), and the pose
   * arrows.
   */
  show(result, rayKind = 'estimate') {
    this.source.clear();
    if (rayKind.startsWith('extents_')) {
      for (const ray of result.extents?.[`rays_at_${rayKind.slice(8)}`] || []) this.source.addFeature(extentRayFeature(ray));
    }
    const rays = rayKind === 'none' || rayKind.startsWith('extents_') ? null : result.rays?.[rayKind];
    for (const ray of rays || []) this.source.addFeature(rayFeature(ray, result.cameras));
    this.#addModes(result);
    const ellipse = ellipseFeature(result);
    if (ellipse) this.source.addFeature(ellipse);
    if (result.ground_truth) this.#addPose(result.ground_truth, 'ground_truth');
    if (result.refined && result.global) this.source.addFeature(globalFeature(result.global));
    this.#addPose(answerPose(result), 'estimate');
  }

  /**
   * Pick out the extent rays of camera `camera` that fall in an extent of `label` (what the
   * camera says those rays should hit); `null` restores every ray.
   */
  highlightExtent(camera, label) {
    for (const f of this.source.getFeatures()) if (f.get('kind') === 'extent-ray') highlightExtentRay(f, camera, label);
  }

  #addPose(pose, kind) {
    for (const f of poseFeatures(pose, kind)) this.source.addFeature(f);
  }

  /** The modes among the best hypotheses: a ring per mode sized by its share, labelled. */
  #addModes(result) {
    const modes = result.modes || [];
    if (modes.length < 2) return;
    modes.forEach((m, k) => this.source.addFeature(modeFeature(m, k)));
  }
}

/** One mode (`m`: {x, y, share, chosen}, the `k`-th). */
function modeFeature(m, k) {
  const f = new Feature({ geometry: new Point([m.x, m.y]) });
  f.setProperties({ kind: 'mode', share: m.share, chosen: !!m.chosen, index: k });
  f.setStyle(
    new Style({
      image: new CircleStyle({
        radius: 5 + 14 * Math.sqrt(m.share),
        fill: new Fill({ color: m.chosen ? 'rgba(37,99,235,0.18)' : 'rgba(124,58,237,0.18)' }),
        stroke: new Stroke({ color: m.chosen ? UNCERTAINTY_COLORS.ellipse : UNCERTAINTY_COLORS.mode, width: 2 }),
      }),
      text: new Text({
        text: `${Math.round(100 * m.share)}%`,
        offsetY: -(12 + 14 * Math.sqrt(m.share)),
        font: '11px system-ui, sans-serif',
        fill: new Fill({ color: UNCERTAINTY_COLORS.mode }),
        stroke: new Stroke({ color: '#ffffff', width: 3 }),
      }),
      zIndex: 9,
    }),
  );
  return f;
}

/** The global step's pose before refinement: a small hollow dot. */
function globalFeature(pose) {
  const f = new Feature({ geometry: new Point([pose.x, pose.y]) });
  f.set('kind', 'global');
  f.setStyle(
    new Style({
      image: new CircleStyle({ radius: 4, fill: new Fill({ color: '#ffffff' }), stroke: new Stroke({ color: POSE_COLORS.global, width: 2 }) }),
      zIndex: 12,
    }),
  );
  return f;
}
