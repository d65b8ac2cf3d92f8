// The footprint document being edited: an OpenLayers vector source whose features carry
// their original GeoJSON members, so a save writes back every property and foreign member
// it did not touch. Coordinates are local map metres (x right, y up), unprojected.

import VectorSource from 'ol/source/Vector.js';
import Feature from 'ol/Feature.js';
import Polygon from 'ol/geom/Polygon.js';
import MultiPolygon from 'ol/geom/MultiPolygon.js';

/** Round to micrometres: drops floating-point noise from drawing, keeps real precision. */
const round = (v) => Math.round(v * 1e6) / 1e6;

function closeRing(ring) {
  const out = ring.map(([x, y]) => [round(x), round(y)]);
  const [fx, fy] = out[0] || [];
  const last = out[out.length - 1];
  if (out.length && (last[0] !== fx || last[1] !== fy)) out.push([fx, fy]);
  return out;
}

/** A fresh footprint id, `fp-` + 8 random base-36 characters, unique in `taken`. */
export function newFootprintId(taken) {
  for (;;) {
    const bytes = crypto.getRandomValues(new Uint8Array(8));
    const id = 'fp-' + Array.from(bytes, (b) => (b % 36).toString(36)).join('');
    if (!taken.has(id)) return id;
  }
}

export class FootprintDoc extends EventTarget {
  constructor() {
    super();
    this.source = new VectorSource();
    /** Top-level members of the FeatureCollection other than `features` (e.g. `name`). */
    this.meta = { type: 'FeatureCollection' };
    this.mapName = null;
    this.version = null;
    /** Snapshot of the last loaded/saved state: unsaved = snapshot() differs from it. */
    this.savedSnapshot = '[]';
    /**
     * Labels dropped from recognition (the ablation panel, the advisor's `drop`): not part
     * of the saved map, but of the undo history, so dropping a label is an undoable edit.
     */
    this.excluded = [];
  }

  /** Replace everything with a server FeatureCollection at `version`. */
  load(mapName, collection, version) {
    const { features = [], ...meta } = collection || {};
    this.meta = { type: 'FeatureCollection', ...meta };
    this.mapName = mapName;
    this.version = version;
    this.#setFeatures(features);
    this.savedSnapshot = this.snapshot();
    const labels = new Set(features.map((f) => f?.properties?.label));
    this.excluded = this.excluded.filter((l) => labels.has(l));
    this.#changed('load');
  }

  /** Build an OL feature from a GeoJSON Feature object, keeping its other members. */
  static featureFromGeoJSON(obj) {
    // Every member but `type` and the two rebuilt here is kept as it came.
    const { geometry, properties, ...members } = obj;
    delete members.type;
    let geom;
    if (geometry?.type === 'Polygon') geom = new Polygon(geometry.coordinates);
    else if (geometry?.type === 'MultiPolygon') geom = new MultiPolygon(geometry.coordinates);
    else throw new Error(`unsupported geometry ${geometry?.type}`);
    const f = new Feature({ geometry: geom });
    f.set('props', { ...(properties || {}) });
    f.set('members', members);
    f.setId(properties?.id);
    return f;
  }

  static featureToGeoJSON(f) {
    const g = f.getGeometry();
    const type = g.getType();
    const coordinates =
      type === 'Polygon'
        ? g.getCoordinates().map(closeRing)
        : g.getCoordinates().map((poly) => poly.map(closeRing));
    return { type: 'Feature', ...(f.get('members') || {}), properties: { ...f.get('props') }, geometry: { type, coordinates } };
  }

  #setFeatures(featureObjects) {
    // Not the fast clear: Snap and Modify drop removed features from their indexes on
    // removefeature events, so undo must not leave ghosts to snap to.
    this.source.clear();
    this.source.addFeatures(
      featureObjects.map((o, i) => {
        const f = FootprintDoc.featureFromGeoJSON(o);
        f.set('order', i, true);
        return f;
      }),
    );
  }

  /** Features in document order (insertion order of the source). */
  features() {
    return this.source.getFeatures().slice().sort((a, b) => (a.get('order') ?? 0) - (b.get('order') ?? 0));
  }

  toGeoJSON() {
    return { ...this.meta, features: this.features().map((f) => FootprintDoc.featureToGeoJSON(f)) };
  }

  /** The text PUT to the server. */
  toText() {
    return JSON.stringify(this.toGeoJSON(), null, 2) + '\n';
  }

  snapshot() {
    return JSON.stringify(this.features().map((f) => FootprintDoc.featureToGeoJSON(f)));
  }

  /** Go back to a snapshot (undo/redo). */
  restore(snapshot) {
    this.#setFeatures(JSON.parse(snapshot));
    this.#changed('restore');
  }

  /** The state undo/redo steps through: the features and the labels dropped from recognition. */
  undoState() {
    return `${this.snapshot()}\n${JSON.stringify(this.excluded)}`;
  }

  restoreUndoState(state) {
    const cut = state.lastIndexOf('\n');
    this.excluded = JSON.parse(state.slice(cut + 1));
    this.restore(state.slice(0, cut));
  }

  /** Drop these labels from recognition (and no others). */
  setExcluded(labels) {
    this.excluded = [...new Set(labels)].sort();
    this.#changed('exclude');
  }

  isDirty() {
    return this.snapshot() !== this.savedSnapshot;
  }

  /** The server now holds `snapshot` (default: the current state) as `version`. */
  markSaved(version, snapshot = this.snapshot()) {
    this.version = version;
    this.savedSnapshot = snapshot;
    this.#changed('saved');
  }

  byId(id) {
    return this.source.getFeatureById(id);
  }

  ids() {
    return new Set(this.source.getFeatures().map((f) => f.get('props').id));
  }

  /** Map label → number of footprints carrying it, sorted by label. */
  labelCounts() {
    const counts = new Map();
    for (const f of this.source.getFeatures()) {
      const l = f.get('props').label ?? '';
      counts.set(l, (counts.get(l) || 0) + 1);
    }
    return new Map([...counts].sort(([a], [b]) => a.localeCompare(b)));
  }

  /**
   * Add a geometry as a new footprint with a fresh id; `extra` are further properties (a
   * copy keeps the original's, e.g. height_m) and `members` foreign members. Returns it.
   */
  addFootprint(geometry, label, extra = {}, members = {}) {
    const f = new Feature({ geometry });
    const id = newFootprintId(this.ids());
    f.set('props', { ...extra, id, label });
    f.set('members', structuredClone(members));
    f.setId(id);
    this.source.addFeature(f);
    this.#changed('add');
    return f;
  }

  remove(features) {
    for (const f of features) this.source.removeFeature(f);
    this.#changed('remove');
  }

  setLabel(features, label) {
    for (const f of features) f.set('props', { ...f.get('props'), label });
    this.#changed('label');
  }

  /** Rename a label on every footprint; returns how many changed. */
  renameLabel(from, to) {
    const hits = this.source.getFeatures().filter((f) => f.get('props').label === from);
    for (const f of hits) f.set('props', { ...f.get('props'), label: to });
    this.#changed('rename');
    return hits.length;
  }

  /** Geometry was changed in place by an interaction. */
  geometryChanged() {
    this.#changed('geometry');
  }

  /** Problems the server would refuse, found before sending. */
  validate() {
    const problems = [];
    for (const f of this.features()) {
      const { id, label } = f.get('props');
      if (!label || !String(label).trim()) problems.push(`footprint ${id} has no label`);
      const g = f.getGeometry();
      const polys = g.getType() === 'Polygon' ? [g.getCoordinates()] : g.getCoordinates();
      for (const poly of polys) {
        const ring = poly[0] || [];
        const distinct = new Set(ring.map(([x, y]) => `${round(x)},${round(y)}`));
        if (distinct.size < 3) problems.push(`footprint ${id} (${label}) needs at least 3 distinct vertices`);
      }
    }
    return problems;
  }

  #changed(kind) {
    // Keep document order stable: new features go last, existing ones keep their place.
    let next = 0;
    for (const f of this.source.getFeatures()) next = Math.max(next, (f.get('order') ?? -1) + 1);
    for (const f of this.source.getFeatures()) if (f.get('order') === undefined) f.set('order', next++, true);
    this.dispatchEvent(new CustomEvent('change', { detail: { kind } }));
  }
}
