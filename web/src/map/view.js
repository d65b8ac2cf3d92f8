// The map view: an OpenLayers map in map metres (a custom projection with units `m`, one
// per map), pan and zoom, a scale bar, and the layers, bottom to top — occupancy grid,
// floor-plan backdrop, localizability, heatmap, footprints, particles, trails, the
// localization answer (layers/). Panels talk to the view; each layer draws one thing.

import Map from 'ol/Map.js';
import View from 'ol/View.js';
import Projection from 'ol/proj/Projection.js';
import { defaults as defaultControls, ScaleLine } from 'ol/control.js';
import { getHeight, getWidth, buffer as bufferExtent, isEmpty as isEmptyExtent } from 'ol/extent.js';
import Collection from 'ol/Collection.js';
import { defaults as defaultInteractions } from 'ol/interaction/defaults.js';
import { OccupancyLayer } from './layers/occupancy.js';
import { BackdropLayer } from './layers/backdrop.js';
import { LocalizabilityLayer } from './layers/localizability.js';
import { HeatmapLayer } from './layers/heatmap.js';
import { FootprintLayer } from './layers/footprints.js';
import { ParticleLayer } from './layers/particles.js';
import { TrailLayer } from './layers/trails.js';
import { ResultLayer } from './layers/result.js';
import { gestureAwareDragPan } from './interactions/pan.js';
import { PosePicker } from './interactions/pose_pick.js';

export class MapView extends EventTarget {
  /**
   * @param {HTMLElement} target
   * @param {import('../model/footprint_doc.js').FootprintDoc} doc
   */
  constructor(target, doc) {
    super();
    this.doc = doc;
    /** Features currently selected by the editor (shared with its interactions). */
    this.selection = new Collection();
    /**
     * The editor's touch gesture in progress (set by the editor), which decides whether one
     * finger pans.
     * @type {{multi: boolean, editing: boolean} | undefined}
     */
    this.gesture = undefined;

    this.layers = {
      occupancy: new OccupancyLayer(),
      backdrop: new BackdropLayer(),
      localizability: new LocalizabilityLayer(),
      heatmap: new HeatmapLayer(),
      footprints: new FootprintLayer(doc.source, this.selection),
      particles: new ParticleLayer(),
      trails: new TrailLayer(),
      result: new ResultLayer(),
    };
    this.layers.backdrop.addEventListener('loaded', () => this.dispatchEvent(new Event('backdrop-loaded')));

    this.map = new Map({
      target,
      layers: Object.values(this.layers).map((l) => l.layer),
      controls: defaultControls({ rotate: false, attribution: false }).extend([
        new ScaleLine({ bar: true, steps: 4, text: false, minWidth: 140, units: 'metric' }),
      ]),
      view: new View({ center: [0, 0], resolution: 0.02 }),
      interactions: defaultInteractions({ dragPan: false }).extend([gestureAwareDragPan(() => this.gesture)]),
    });
    this.posePicker = new PosePicker(this.map);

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
    this.layers.occupancy.show(grid, occupancyUrl, this.projection);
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

  // ---- zoom and coordinates --------------------------------------------------------------

  fit(extent = this.extent) {
    this.map.getView().fit(extent, { padding: [24, 24, 24, 24] });
  }

  fitFeature(feature) {
    const e = feature.getGeometry().getExtent();
    this.map.getView().fit(bufferExtent(e, Math.max(getWidth(e), getHeight(e), 1)), { duration: 250 });
  }

  fitFeatures(features) {
    let e = features[0].getGeometry().getExtent().slice();
    for (const f of features.slice(1)) {
      const g = f.getGeometry().getExtent();
      e = [Math.min(e[0], g[0]), Math.min(e[1], g[1]), Math.max(e[2], g[2]), Math.max(e[3], g[3])];
    }
    this.map.getView().fit(bufferExtent(e, Math.max(getWidth(e), getHeight(e), 2)), { duration: 250 });
  }

  /** Pixel of a map coordinate relative to the map element (for tests and tools). */
  pixelOf(x, y) {
    return this.map.getPixelFromCoordinate([x, y]);
  }

  // ---- footprints (layers/footprints.js) -------------------------------------------------

  get footprintLayer() {
    return this.layers.footprints.layer;
  }

  /** Label highlighted from the label panel, or null. */
  get highlightLabel() {
    return this.layers.footprints.highlightLabel;
  }

  setHighlight(label) {
    this.layers.footprints.setHighlight(label);
  }

  /** Footprint ids highlighted by the advisor. */
  get advisorIds() {
    return this.layers.footprints.advisorIds;
  }

  setAdvisorHighlight(ids) {
    this.layers.footprints.setAdvisorHighlight(ids);
  }

  // ---- floor-plan backdrop (layers/backdrop.js) ------------------------------------------

  /** The backdrop shown ({width, height, transform, opacity, pairs, …}), or null. */
  get backdrop() {
    return this.layers.backdrop.current;
  }

  set backdrop(backdrop) {
    this.layers.backdrop.current = backdrop;
  }

  get backdropImage() {
    return this.layers.backdrop.image;
  }

  get backdropLayer() {
    return this.layers.backdrop.layer;
  }

  /** Show a backdrop from `url` (see BackdropLayer.show), or none. */
  setBackdrop(backdrop, url) {
    this.layers.backdrop.show(backdrop, url, this.projection);
  }

  /** Image pixel under a map point, by the backdrop's current transform (for alignment). */
  backdropPixelOf(coordinate) {
    return this.layers.backdrop.pixelOf(coordinate);
  }

  // ---- the advisor's localizability (layers/localizability.js) ---------------------------

  get localizabilityLayer() {
    return this.layers.localizability.layer;
  }

  /** Show the advisor's layer ({png, extent}), or hide it (null). */
  setLocalizability(layer) {
    this.layers.localizability.show(layer, this.projection);
  }

  // ---- a localization answer (layers/heatmap.js, layers/result.js) -----------------------

  get heatmapLayer() {
    return this.layers.heatmap.layer;
  }

  get resultSource() {
    return this.layers.result.source;
  }

  setHeatmapOpacity(v) {
    this.layers.heatmap.setOpacity(v);
  }

  clearResult() {
    this.layers.result.clear();
    this.layers.heatmap.show(null, this.projection);
  }

  /** Draw a localization result: its heatmap, and the rays of `rayKind` and poses (ResultLayer.show). */
  showResult(result, rayKind = 'estimate') {
    this.layers.heatmap.show(result.heatmap, this.projection);
    this.layers.result.show(result, rayKind);
  }

  /** Pick out the extent rays of `camera` that fall in an extent of `label`; null restores them. */
  highlightExtent(camera, label) {
    this.layers.result.highlightExtent(camera, label);
  }

  // ---- a tracking replay (layers/particles.js, layers/trails.js) -------------------------

  get particleSource() {
    return this.layers.particles.source;
  }

  get trackSource() {
    return this.layers.trails.source;
  }

  /**
   * Draw a tracking replay's state: `particles` ([[x, y, θ, w], …], a subsample), the
   * estimate's `trail` and the ground truth's `truth` ([[x, y], …]), and the last step's
   * 3-σ ellipse and pose arrows (`step`: a frame answer; `step.ground_truth` when known),
   * and the pose the session started around (`start`, or null for a global start).
   */
  showTrack({ particles = [], trail = [], truth = [], step = null, start = null }) {
    this.layers.particles.show(particles);
    this.layers.trails.show({ trail, truth, step, start });
  }

  clearTrack() {
    this.layers.particles.clear();
    this.layers.trails.clear();
  }

  // ---- placing a pose (interactions/pose_pick.js) ----------------------------------------

  /**
   * Let the user place a pose as RViz's "2D Pose Estimate" does (press, drag toward the
   * heading, release). Resolves {x, y, theta}, or null when cancelled.
   */
  pickPose() {
    return this.posePicker.pick();
  }

  /** Stop a pose being placed (its promise resolves null). */
  cancelPick() {
    this.posePicker.cancel();
  }

  /** Until this time (performance.now()), clicks belong to a pose just placed. */
  get pickedUntil() {
    return this.posePicker.pickedUntil;
  }
}
