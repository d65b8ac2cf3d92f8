// A tracking replay's path: the estimate's trail against the ground truth's, the pose the
// session started around, and the last step's 3-σ ellipse and pose arrows.

import VectorLayer from 'ol/layer/Vector.js';
import VectorSource from 'ol/source/Vector.js';
import Feature from 'ol/Feature.js';
import LineString from 'ol/geom/LineString.js';
import { Style, Stroke } from 'ol/style.js';
import { POSE_COLORS } from '../../util/colors.js';
import { answerPose, ellipseFeature, poseFeatures } from '../features/poses.js';

export class TrailLayer {
  constructor() {
    this.source = new VectorSource();
    this.layer = new VectorLayer({ source: this.source, className: 'track-layer' });
  }

  /**
   * Draw the estimate's `trail` and the ground truth's `truth` ([[x, y], …]), the pose the
   * session started around (`start`, or null for a global start), and the last step's
   * ellipse and poses (`step`: a frame answer; `step.ground_truth` when known).
   */
  show({ trail = [], truth = [], step = null, start = null }) {
    this.source.clear();
    this.#line(truth, 'truth-trail', POSE_COLORS.ground_truth, [6, 4]);
    this.#line(trail, 'estimate-trail', POSE_COLORS.estimate, undefined);
    if (start) this.source.addFeatures(poseFeatures(start, 'start'));
    if (!step) return;
    const e = ellipseFeature(step);
    if (e) this.source.addFeature(e);
    if (step.ground_truth) this.source.addFeatures(poseFeatures(step.ground_truth, 'ground_truth'));
    this.source.addFeatures(poseFeatures(answerPose(step), 'estimate'));
  }

  clear() {
    this.source.clear();
  }

  /** A trail drawn over a white casing, so it reads on any background. */
  #line(points, kind, color, dash) {
    if (points.length < 2) return;
    const f = new Feature({ geometry: new LineString(points) });
    f.set('kind', kind);
    f.setStyle([
      new Style({ stroke: new Stroke({ color: '#ffffff', width: 5 }), zIndex: 6 }),
      new Style({ stroke: new Stroke({ color, width: 2.5, lineDash: dash }), zIndex: 7 }),
    ]);
    this.source.addFeature(f);
  }
}
