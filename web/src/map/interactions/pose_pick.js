// Placing a pose on the map as RViz's "2D Pose Estimate" does: press at the robot's
// position, drag toward its heading, release (a press without a drag faces +x).

import VectorLayer from 'ol/layer/Vector.js';
import VectorSource from 'ol/source/Vector.js';
import PointerInteraction from 'ol/interaction/Pointer.js';
import { poseFeatures } from '../features/poses.js';

/** A drag shorter than this (screen pixels) places a pose without turning it. */
const PICK_MIN_DRAG_PX = 8;

export class PosePicker {
  /** @param {import('ol/Map.js').default} map */
  constructor(map) {
    this.map = map;
    /** True while a pose is being placed. */
    this.picking = false;
    /** Until this time (performance.now()), clicks belong to a pose just placed. */
    this.pickedUntil = 0;
  }

  #finish = null;

  /**
   * Let the user place a pose. Resolves {x, y, theta} in map metres and radians, or null
   * when cancelled (Escape, or another pick). While placing, a one-finger or mouse drag
   * places instead of panning.
   */
  pick() {
    this.#finish?.(null);
    return new Promise((resolve) => {
      const source = new VectorSource();
      const layer = new VectorLayer({ source, zIndex: 60, className: 'pose-pick-layer' });
      let origin = null;
      let pose = null;
      const draw = () => {
        source.clear();
        if (pose) source.addFeatures(poseFeatures(pose, 'start'));
      };
      const interaction = new PointerInteraction({
        handleDownEvent: (e) => {
          // A second finger is a pinch, not a placement.
          if (origin || e.originalEvent.isPrimary === false) return false;
          origin = { coordinate: e.coordinate, pixel: e.pixel };
          pose = { x: e.coordinate[0], y: e.coordinate[1], theta: 0 };
          draw();
          return true;
        },
        handleDragEvent: (e) => {
          // A few pixels of jitter from a finger say nothing of the heading.
          if (Math.hypot(e.pixel[0] - origin.pixel[0], e.pixel[1] - origin.pixel[1]) < PICK_MIN_DRAG_PX) return;
          pose.theta = Math.atan2(e.coordinate[1] - origin.coordinate[1], e.coordinate[0] - origin.coordinate[0]);
          draw();
        },
        handleUpEvent: () => {
          finish(pose);
          return false;
        },
      });
      const onKey = (e) => {
        if (e.key === 'Escape') finish(null);
      };
      const finish = (p) => {
        this.map.removeInteraction(interaction);
        this.map.removeLayer(layer);
        document.removeEventListener('keydown', onKey);
        this.#finish = null;
        this.picking = false;
        // The press that placed the pose arrives late as a (single)click: not an edit.
        this.pickedUntil = performance.now() + 400;
        resolve(p);
      };
      this.#finish = finish;
      this.picking = true;
      document.addEventListener('keydown', onKey);
      this.map.addLayer(layer);
      // Added last, it sees a press before DragPan and, taking it, keeps the map still.
      this.map.addInteraction(interaction);
    });
  }

  /** Stop a pose being placed (its promise resolves null). */
  cancel() {
    this.#finish?.(null);
  }
}
