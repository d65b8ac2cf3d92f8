// The map view: the occupancy grid as a static image in map metres (a custom projection
// with units `m`), footprints with their labels, a scale bar, pan and zoom, and the
// localization overlays (heatmap, rays, estimate and ground-truth arrows).

import Map from 'ol/Map.js';
import View from 'ol/View.js';
import Projection from 'ol/proj/Projection.js';
import ImageLayer from 'ol/layer/Image.js';
import VectorLayer from 'ol/layer/Vector.js';
import ImageStatic from 'ol/source/ImageStatic.js';
import ImageCanvasSource from 'ol/source/ImageCanvas.js';
import VectorSource from 'ol/source/Vector.js';
import Feature from 'ol/Feature.js';
import LineString from 'ol/geom/LineString.js';
import Polygon from 'ol/geom/Polygon.js';
import Point from 'ol/geom/Point.js';
import { Style, Fill, Stroke, Text, Circle as CircleStyle } from 'ol/style.js';
import { defaults as defaultControls, ScaleLine } from 'ol/control.js';
import { getHeight, getWidth, buffer as bufferExtent, isEmpty as isEmptyExtent } from 'ol/extent.js';
import Collection from 'ol/Collection.js';
import DragPan from 'ol/interaction/DragPan.js';
import PointerInteraction from 'ol/interaction/Pointer.js';
import { defaults as defaultInteractions } from 'ol/interaction/defaults.js';
import { noModifierKeys, primaryAction } from 'ol/events/condition.js';
import { labelColor, RAY_COLORS, EXTENT_RAY_COLORS, POSE_COLORS, UNCERTAINTY_COLORS } from './colors.js';

export class MapView extends EventTarget {
  /**
   * @param {HTMLElement} target
   * @param {import('./doc.js').FootprintDoc} doc
   */
  constructor(target, doc) {
    super();
    this.doc = doc;
    /** Features currently selected by the editor (shared with its interactions). */
    this.selection = new Collection();
    /** Label highlighted from the label panel, or null. */
    this.highlightLabel = null;

    this.occupancyLayer = new ImageLayer({ className: 'occupancy-layer' });
    this.heatmapLayer = new ImageLayer({ opacity: 0.6, visible: false });
    /** The floor-plan backdrop, drawn with its image → map transform (any rotation). */
    this.backdropLayer = new ImageLayer({ className: 'backdrop-layer', visible: false });
    this.backdrop = null;
    /** The advisor's localizability layer (expected error per position). */
    this.localizabilityLayer = new ImageLayer({ opacity: 0.55, visible: false, className: 'localizability-layer' });
    /** Footprint ids highlighted by the advisor. */
    this.advisorIds = new Set();
    this.footprintLayer = new VectorLayer({
      source: doc.source,
      style: (f, res) => this.#footprintStyle(f, res),
      updateWhileInteracting: true,
    });
    this.resultSource = new VectorSource();
    this.resultLayer = new VectorLayer({ source: this.resultSource });
    /** A tracking replay (track.js): particles, the two trails, the ellipse, the poses. */
    this.particleSource = new VectorSource();
    this.particleLayer = new VectorLayer({ source: this.particleSource, className: 'particle-layer', style: PARTICLE_STYLE });
    this.trackSource = new VectorSource();
    this.trackLayer = new VectorLayer({ source: this.trackSource, className: 'track-layer' });

    this.map = new Map({
      target,
      layers: [
        this.occupancyLayer,
        this.backdropLayer,
        this.localizabilityLayer,
        this.heatmapLayer,
        this.footprintLayer,
        this.particleLayer,
        this.trackLayer,
        this.resultLayer,
      ],
      controls: defaultControls({ rotate: false, attribution: false }).extend([
        new ScaleLine({ bar: true, steps: 4, text: false, minWidth: 140, units: 'metric' }),
      ]),
      view: new View({ center: [0, 0], resolution: 0.02 }),
      // One finger pans unless it started an edit (the editor's touch gesture, set as
      // `this.gesture`); two fingers always pan and zoom.
      interactions: defaultInteractions({ dragPan: false }).extend([
        new DragPan({
          condition: (e) => {
            const g = this.gesture;
            if (e.originalEvent.pointerType === 'touch' && g) return g.multi || !g.editing;
            return noModifierKeys(e) && primaryAction(e);
          },
        }),
      ]),
    });

    this.selection.on(['add', 'remove'], () => this.footprintLayer.changed());
    this.map.on('pointermove', (e) => {
      const [x, y] = e.coordinate;
      this.dispatchEvent(new CustomEvent('pointer', { detail: { x, y } }));
    });
  }

  /**
   * Set up the view for a map: the projection spans the grid (or the footprints when the
   * map has no grid) and the occupancy image covers grid.extent exactly.
   */
  setMap(name, grid, occupancyUrl) {
    let extent = grid?.extent;
    if (!extent) {
      extent = this.doc.source.getExtent();
      if (!extent || isEmptyExtent(extent) || !isFinite(extent[0])) extent = [0, 0, 10, 10];
    }
    this.extent = extent;
    const pad = Math.max(getWidth(extent), getHeight(extent)) * 0.5;
    this.projection = new Projection({
      code: `vlgloc:${name}`,
      units: 'm',
      extent: bufferExtent(extent, pad),
    });
    this.occupancyLayer.setSource(
      grid
        ? new ImageStatic({ url: occupancyUrl, imageExtent: grid.extent, projection: this.projection, interpolate: false })
        : null,
    );
    this.clearResult();
    this.map.setView(
      new View({
        projection: this.projection,
        center: [(extent[0] + extent[2]) / 2, (extent[1] + extent[3]) / 2],
        extent: this.projection.getExtent(),
        constrainOnlyCenter: true,
        maxResolution: pad / 50,
        minResolution: 0.0005,
      }),
    );
    this.fit();
  }

  /**
   * Show a backdrop ({width, height, transform: [a, b, c, d, e, f], opacity}, map point =
   * (a u + b v + c, d u + e v + f) for image pixel (u, v)) from `url`, or none.
   */
  setBackdrop(backdrop, url) {
    this.backdrop = backdrop && !backdrop.error ? backdrop : null;
    if (!this.backdrop) {
      this.backdropLayer.setSource(null);
      this.backdropLayer.setVisible(false);
      return;
    }
    const img = new Image();
    const [a, b, c, d, e, f] = backdrop.transform;
    const source = new ImageCanvasSource({
      projection: this.projection,
      ratio: 1,
      canvasFunction: (extent, resolution, pixelRatio, size) => {
        const canvas = document.createElement('canvas');
        canvas.width = size[0];
        canvas.height = size[1];
        if (img.complete && img.naturalWidth) {
          const ctx = canvas.getContext('2d');
          const s = size[0] / (extent[2] - extent[0]);
          ctx.imageSmoothingEnabled = true;
          ctx.setTransform(s * a, -s * d, s * b, -s * e, s * (c - extent[0]), s * (extent[3] - f));
          ctx.drawImage(img, 0, 0);
        }
        return canvas;
      },
    });
    img.onload = () => {
      source.changed();
      this.dispatchEvent(new Event('backdrop-loaded'));
    };
    img.src = url;
    this.backdropImage = img;
    this.backdropLayer.setSource(source);
    this.backdropLayer.setOpacity(backdrop.opacity ?? 0.5);
    this.backdropLayer.setVisible(true);
  }

  /** Image pixel under a map point, by the backdrop's current transform (for alignment). */
  backdropPixelOf([x, y]) {
    const [a, b, c, d, e, f] = this.backdrop.transform;
    const det = a * e - b * d;
    const dx = x - c;
    const dy = y - f;
    return [(e * dx - b * dy) / det, (-d * dx + a * dy) / det];
  }

  fit(extent = this.extent) {
    this.map.getView().fit(extent, { padding: [24, 24, 24, 24] });
  }

  fitFeature(feature) {
    const e = feature.getGeometry().getExtent();
    this.map.getView().fit(bufferExtent(e, Math.max(getWidth(e), getHeight(e), 1)), { duration: 250 });
  }

  /** Show the advisor's layer ({png, extent}), or hide it (null). */
  setLocalizability(layer) {
    if (!layer || !this.projection) {
      this.localizabilityLayer.setVisible(false);
      return;
    }
    if (this.localizabilityLayer.get('png') !== layer.png) {
      this.localizabilityLayer.setSource(
        new ImageStatic({ url: layer.png, imageExtent: layer.extent, projection: this.projection, interpolate: false }),
      );
      this.localizabilityLayer.set('png', layer.png);
    }
    this.localizabilityLayer.setVisible(true);
  }

  setAdvisorHighlight(ids) {
    this.advisorIds = new Set(ids);
    this.footprintLayer.changed();
  }

  fitFeatures(features) {
    let e = features[0].getGeometry().getExtent().slice();
    for (const f of features.slice(1)) {
      const g = f.getGeometry().getExtent();
      e = [Math.min(e[0], g[0]), Math.min(e[1], g[1]), Math.max(e[2], g[2]), Math.max(e[3], g[3])];
    }
    this.map.getView().fit(bufferExtent(e, Math.max(getWidth(e), getHeight(e), 2)), { duration: 250 });
  }

  setHighlight(label) {
    this.highlightLabel = label;
    this.footprintLayer.changed();
  }

  /** Pixel of a map coordinate relative to the map element (for tests and tools). */
  pixelOf(x, y) {
    return this.map.getPixelFromCoordinate([x, y]);
  }

  #footprintStyle(feature, resolution) {
    const { label = '', id } = feature.get('props') || {};
    const selected = this.selection.getArray().includes(feature);
    const advised = this.advisorIds.has(id);
    const hl = this.highlightLabel;
    const dim = hl !== null && label !== hl;
    const strong = hl !== null && label === hl;
    const ext = feature.getGeometry().getExtent();
    const w = getWidth(ext) / resolution;
    const h = getHeight(ext) / resolution;
    const vertical = h > w * 1.6 && label.length * 6.5 > w;
    const fontPx = strong || selected ? 13 : 12;
    return new Style({
      fill: new Fill({ color: labelColor(label, dim ? 0.15 : strong ? 0.8 : 0.55) }),
      stroke: new Stroke({
        color: selected ? '#111827' : advised ? '#db2777' : labelColor(label, dim ? 0.35 : 1),
        width: selected ? 3 : advised ? 4 : strong ? 2.5 : 1.5,
        lineDash: selected ? [6, 4] : advised ? [8, 4] : undefined,
      }),
      text: new Text({
        text: label,
        font: `${strong || selected ? 'bold ' : ''}${fontPx}px system-ui, sans-serif`,
        fill: new Fill({ color: dim ? 'rgba(17,24,39,0.35)' : '#111827' }),
        stroke: new Stroke({ color: 'rgba(255,255,255,0.9)', width: 3 }),
        overflow: true,
        rotation: vertical ? -Math.PI / 2 : 0,
      }),
      zIndex: selected ? 3 : strong || advised ? 2 : 1,
    });
  }

  // ---- localization overlays -------------------------------------------------------------

  setHeatmap(heatmap) {
    if (!heatmap) {
      this.heatmapLayer.setVisible(false);
      this.heatmapLayer.setSource(null);
      return;
    }
    this.heatmapLayer.setSource(
      new ImageStatic({ url: heatmap.png, imageExtent: heatmap.extent, projection: this.projection, interpolate: false }),
    );
    this.heatmapLayer.setVisible(true);
  }

  setHeatmapOpacity(v) {
    this.heatmapLayer.setOpacity(v);
  }

  clearResult() {
    this.resultSource.clear();
    this.setHeatmap(null);
  }

  /**
   * Draw a localization result: heatmap, rays (from `rayKind`: estimate | ground_truth |
   * extents_estimate | extents_ground_truth | none) coloured by whether their hit label was
   * recognized (extent rays: whether it agrees with where the camera saw it), and the pose
   * arrows.
   */
  showResult(result, rayKind = 'estimate') {
    this.resultSource.clear();
    this.setHeatmap(result.heatmap);
    if (rayKind.startsWith('extents_')) this.#addExtentRays(result.extents?.[`rays_at_${rayKind.slice(8)}`]);
    const rays = rayKind === 'none' || rayKind.startsWith('extents_') ? null : result.rays?.[rayKind];
    for (const ray of rays || []) {
      const status = rayStatus(ray, result.cameras);
      const f = new Feature({ geometry: new LineString([ray.from, ray.to]) });
      f.setProperties({ kind: 'ray', status, camera: ray.camera, label: ray.label ?? null });
      f.setStyle(
        new Style({
          stroke: new Stroke({ color: RAY_COLORS[status], width: status === 'none' ? 1 : 1.8, lineDash: status === 'none' ? [4, 4] : undefined }),
        }),
      );
      this.resultSource.addFeature(f);
    }
    this.#addModes(result);
    this.#addEllipse(result);
    if (result.ground_truth) this.#addPose(result.ground_truth, 'ground_truth');
    if (result.refined && result.global) this.#addGlobal(result.global);
    this.#addPose(answerPose(result), 'estimate');
  }

  /** The answer's 3-σ ellipse (x–y marginal of its covariance), orange when ambiguous. */
  #addEllipse(result) {
    const f = ellipseFeature(result);
    if (f) this.resultSource.addFeature(f);
  }

  /** The modes among the best hypotheses: a ring per mode sized by its share, labelled. */
  #addModes(result) {
    const modes = result.modes || [];
    if (modes.length < 2) return;
    modes.forEach((m, k) => {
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
      this.resultSource.addFeature(f);
    });
  }

  /** The global step's pose before refinement: a small hollow dot. */
  #addGlobal(pose) {
    const f = new Feature({ geometry: new Point([pose.x, pose.y]) });
    f.set('kind', 'global');
    f.setStyle(
      new Style({
        image: new CircleStyle({ radius: 4, fill: new Fill({ color: '#ffffff' }), stroke: new Stroke({ color: POSE_COLORS.global, width: 2 }) }),
        zIndex: 12,
      }),
    );
    this.resultSource.addFeature(f);
  }

  /** The extent rays, coloured by agreement, each knowing which extents it falls in. */
  #addExtentRays(rays) {
    for (const ray of rays || []) {
      const status = extentRayStatus(ray);
      const f = new Feature({ geometry: new LineString([ray.from, ray.to]) });
      f.setProperties({ kind: 'extent-ray', status, camera: ray.camera, u: ray.u, label: ray.label ?? null, expected: ray.expected || [] });
      f.setStyle(
        new Style({
          stroke: new Stroke({ color: EXTENT_RAY_COLORS[status], width: status === 'silent' ? 1 : 1.8, lineDash: status === 'silent' ? [3, 4] : undefined }),
        }),
      );
      this.resultSource.addFeature(f);
    }
  }

  /**
   * Pick out the extent rays of camera `camera` that fall in an extent of `label` (what the
   * camera says those rays should hit); `null` restores every ray.
   */
  highlightExtent(camera, label) {
    for (const f of this.resultSource.getFeatures()) {
      if (f.get('kind') !== 'extent-ray') continue;
      const status = f.get('status');
      const on = camera === null || (f.get('camera') === camera && f.get('expected').includes(label));
      f.set('highlighted', camera !== null && on);
      const color = on ? EXTENT_RAY_COLORS[status] : 'rgba(156, 163, 175, 0.25)';
      const width = camera !== null && on ? 3.5 : status === 'silent' ? 1 : 1.8;
      f.setStyle(new Style({ stroke: new Stroke({ color, width, lineDash: status === 'silent' && !(camera !== null && on) ? [3, 4] : undefined }) }));
    }
  }

  #addPose(pose, kind) {
    for (const f of poseFeatures(pose, kind)) this.resultSource.addFeature(f);
  }

  /**
   * Draw a tracking replay's state: `particles` ([[x, y, θ, w], …], a subsample), the
   * estimate's `trail` and the ground truth's `truth` ([[x, y], …]), and the last step's
   * 3-σ ellipse and pose arrows (`step`: a frame answer; `step.ground_truth` when known),
   * and the pose the session started around (`start`, or null for a global start).
   */
  showTrack({ particles = [], trail = [], truth = [], step = null, start = null }) {
    this.particleSource.clear();
    this.particleSource.addFeatures(
      particles.map((p) => {
        const f = new Feature({ geometry: new Point([p[0], p[1]]) });
        f.set('kind', 'particle');
        return f;
      }),
    );
    this.trackSource.clear();
    const line = (points, kind, color, dash) => {
      if (points.length < 2) return;
      const f = new Feature({ geometry: new LineString(points) });
      f.set('kind', kind);
      f.setStyle([
        new Style({ stroke: new Stroke({ color: '#ffffff', width: 5 }), zIndex: 6 }),
        new Style({ stroke: new Stroke({ color, width: 2.5, lineDash: dash }), zIndex: 7 }),
      ]);
      this.trackSource.addFeature(f);
    };
    line(truth, 'truth-trail', POSE_COLORS.ground_truth, [6, 4]);
    line(trail, 'estimate-trail', POSE_COLORS.estimate, undefined);
    if (start) this.trackSource.addFeatures(poseFeatures(start, 'start'));
    if (!step) return;
    const e = ellipseFeature(step);
    if (e) this.trackSource.addFeature(e);
    if (step.ground_truth) this.trackSource.addFeatures(poseFeatures(step.ground_truth, 'ground_truth'));
    this.trackSource.addFeatures(poseFeatures(answerPose(step), 'estimate'));
  }

  clearTrack() {
    this.particleSource.clear();
    this.trackSource.clear();
  }

  /**
   * Let the user place a pose as RViz's "2D Pose Estimate" does: press at the robot's
   * position, drag toward its heading, release (a press without a drag faces +x). Resolves
   * {x, y, theta} in map metres and radians, or null when cancelled (Escape, or another
   * pick). While placing, a one-finger or mouse drag places instead of panning.
   */
  pickPose() {
    this.#finishPick?.(null);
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
        this.#finishPick = null;
        this.picking = false;
        // The press that placed the pose arrives late as a (single)click: not an edit.
        this.pickedUntil = performance.now() + 400;
        resolve(p);
      };
      this.#finishPick = finish;
      this.picking = true;
      document.addEventListener('keydown', onKey);
      this.map.addLayer(layer);
      // Added last, it sees a press before DragPan and, taking it, keeps the map still.
      this.map.addInteraction(interaction);
    });
  }

  /** Stop a pose being placed (its promise resolves null). */
  cancelPick() {
    this.#finishPick?.(null);
  }

  #finishPick = null;
  /** Until this time (performance.now()), clicks belong to a pose just placed. */
  pickedUntil = 0;
}

/** A drag shorter than this (screen pixels) places a pose without turning it. */
const PICK_MIN_DRAG_PX = 8;

const PARTICLE_STYLE = new Style({
  image: new CircleStyle({ radius: 1.8, fill: new Fill({ color: 'rgba(220, 38, 38, 0.55)' }) }),
});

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

/** A pose arrow with its dot and name (`kind`: estimate | ground_truth). */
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

/** The answer's pose (refined when the server refined it). */
export function answerPose(result) {
  return { x: result.x, y: result.y, theta: result.theta };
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

/** agree | contradict | silent for one extent ray (its `agreement`: +1, −1, 0). */
export function extentRayStatus(ray) {
  return ray.agreement > 0 ? 'agree' : ray.agreement < 0 ? 'contradict' : 'silent';
}

/** match | miss | excluded | none for one ray, given the per-camera result. */
export function rayStatus(ray, cameras) {
  if (ray.hit?.kind !== 'footprint' || !ray.label) return 'none';
  const cam = cameras?.[ray.camera] || {};
  if ((cam.excluded || []).includes(ray.label)) return 'excluded';
  return (cam.recognized || []).includes(ray.label) ? 'match' : 'miss';
}
