// Editing tools on the map view: select, move/insert/delete vertices, drag whole
// footprints, draw rectangles and polygons (tools.js), snapping, multi-selection, delete,
// relabel, undo/redo, the label-only role; the touch gesture guard (gestures.js) and the
// keyboard shortcuts (keyboard.js). Every finished edit commits one undo step.

import Modify from 'ol/interaction/Modify.js';
import Snap from 'ol/interaction/Snap.js';
import Translate from 'ol/interaction/Translate.js';
import DragBox from 'ol/interaction/DragBox.js';
import Polygon from 'ol/geom/Polygon.js';
import { altKeyOnly, singleClick, shiftKeyOnly, primaryAction } from 'ol/events/condition.js';
import { Style, Fill, Stroke, Circle as CircleStyle } from 'ol/style.js';
import { intersects as extentsIntersect } from 'ol/extent.js';
import { Gesture, guarded, watchGestures, TOUCH } from './gestures.js';
import { handleKey } from './keyboard.js';
import { TOOL_HINTS, drawInteraction, sketchText } from './tools.js';

const HANDLE_RADIUS = TOUCH ? 13 : 6;
const PIXEL_TOLERANCE = TOUCH ? 26 : 8;
const HIT_TOLERANCE = TOUCH ? 8 : 2;

const vertexStyle = new Style({
  image: new CircleStyle({ radius: HANDLE_RADIUS, fill: new Fill({ color: 'rgba(255, 255, 255, 0.9)' }), stroke: new Stroke({ color: '#111827', width: 2 }) }),
});

export class Editor extends EventTarget {
  /**
   * @param {import('../map/view.js').MapView} view
   * @param {import('../model/footprint_doc.js').FootprintDoc} doc
   * @param {import('../model/undo.js').UndoStack} undo
   */
  constructor(view, doc, undo) {
    super();
    this.view = view;
    this.doc = doc;
    this.undo = undo;
    this.map = view.map;
    this.selection = view.selection;
    this.tool = 'select';
    this.drawing = false;
    /** Label given to the next drawn footprint (the last one applied). */
    this.lastLabel = '';
    this.ignoreClicksUntil = 0;
    this.gesture = new Gesture();
    view.gesture = this.gesture;

    const G = (Base) => guarded(Base, this.gesture);
    this.translate = new (G(Translate))({ features: this.selection, hitTolerance: HIT_TOLERANCE, condition: (e) => !e.originalEvent.shiftKey });
    this.modify = new (G(Modify))({
      features: this.selection,
      pixelTolerance: PIXEL_TOLERANCE,
      style: vertexStyle,
      // Shift+click selects more: it never moves or inserts a vertex.
      condition: (e) => primaryAction(e) && !e.originalEvent.shiftKey,
      deleteCondition: (e) => (altKeyOnly(e) && singleClick(e)) || e.type === 'dblclick',
    });
    this.snap = new Snap({ source: doc.source, pixelTolerance: 10, vertex: true, edge: true });
    // Shift+drag (select tool) or any one-finger drag (selection mode) selects a box.
    this.dragBox = new (G(DragBox))({
      condition: (e) => primaryAction(e) && (this.tool === 'multi' || shiftKeyOnly(e)),
      className: 'select-box',
    });
    this.dragBox.on('boxend', () => this.#boxSelect(this.dragBox.getGeometry().getExtent()));
    this.draw = null;

    // A drag from inside a footprint moves it rigidly: snapping the grab point to some
    // nearby edge would make it jump, so snapping pauses while translating.
    this.translate.on('translatestart', () => {
      this.snapWasActive = this.snap.getActive();
      this.snap.setActive(false);
    });
    this.translate.on('translateend', () => {
      this.snap.setActive(this.snapWasActive);
      this.#committed();
    });
    this.modify.on('modifyend', () => this.#committed());

    // Interactions added later see events first: Modify before Translate, Snap before all.
    this.map.addInteraction(this.dragBox);
    this.map.addInteraction(this.translate);
    this.map.addInteraction(this.modify);
    this.map.addInteraction(this.snap);

    watchGestures(this);

    this.map.on('singleclick', (e) => {
      // The click that finished a drawing arrives late as a singleclick: not a selection.
      if (!['select', 'multi'].includes(this.tool) || performance.now() < Math.max(this.ignoreClicksUntil, this.view.pickedUntil)) return;
      if (this.gesture.multi || this.gesture.longPressed || this.suspended) return;
      // Alt+click deletes a vertex of the selection (Modify): keep the selection as it is.
      if (e.originalEvent.altKey) return;
      // Adding to the selection happens on `click` (below), which quick taps do not merge.
      if (this.tool === 'multi' || e.originalEvent.shiftKey) return;
      const hit = this.featureAt(e.pixel);
      // Re-selecting the selected feature would reset Modify's vertex under the pointer.
      if (hit !== this.selected() || this.selection.getLength() > 1) this.select(hit);
    });

    // Shift+click and taps in selection mode toggle at once: OpenLayers turns two quick
    // clicks into one dblclick and drops their singleclicks, `click` comes for each.
    this.map.on('click', (e) => {
      if (!(this.tool === 'multi' || (this.tool === 'select' && e.originalEvent.shiftKey))) return;
      if (performance.now() < this.view.pickedUntil) return;
      if (this.gesture.multi || this.gesture.longPressed || this.suspended || e.originalEvent.altKey) return;
      const hit = this.featureAt(e.pixel);
      if (hit) this.toggle(hit);
    });

    document.addEventListener('keydown', (e) => handleKey(this, e));
    this.setTool('select');
  }

  /** The footprint under a pixel of the map, or null. */
  featureAt(pixel) {
    let hit = null;
    this.map.forEachFeatureAtPixel(pixel, (f) => ((hit = f), true), {
      layerFilter: (l) => l === this.view.footprintLayer,
      hitTolerance: HIT_TOLERANCE,
    });
    return hit;
  }

  setSnapping(on) {
    this.snap.setActive(on);
  }

  /**
   * The label-only role: selecting and relabelling stay, every geometry edit goes (the
   * server refuses them anyway; this keeps staff from making edits they cannot save).
   */
  setLabelOnly(on) {
    this.labelOnly = on;
    this.setTool(['select', 'multi'].includes(this.tool) ? this.tool : 'select');
  }

  #geometryAllowed() {
    if (this.labelOnly) {
      this.dispatchEvent(new CustomEvent('problem', { detail: { text: 'Your token may change labels only: shapes stay as they are.' } }));
      return false;
    }
    return true;
  }

  setTool(tool) {
    if (this.labelOnly && !['select', 'multi'].includes(tool)) tool = 'select';
    if (this.draw) {
      this.map.removeInteraction(this.draw);
      this.draw = null;
    }
    this.#measure(null);
    this.drawing = false;
    const wasMulti = this.tool === 'multi';
    this.tool = tool;
    const editing = tool === 'select';
    this.translate.setActive(editing && !this.labelOnly);
    this.modify.setActive(editing && !this.labelOnly);
    this.dragBox.setActive(editing || tool === 'multi');
    if (tool === 'multi' || (wasMulti && editing)) {
      // Keep the selection when switching between the two selection tools.
    } else if (!editing) this.select(null);
    if (!editing && tool !== 'multi') {
      this.draw = drawInteraction(tool, this.gesture);
      this.draw.on('drawstart', (e) => {
        this.drawing = true;
        const geom = e.feature.getGeometry();
        geom.on('change', () => this.#measure(geom));
      });
      this.draw.on('drawabort', () => {
        this.drawing = false;
        this.#measure(null);
      });
      this.draw.on('drawend', (e) => {
        this.drawing = false;
        this.#measure(null);
        this.ignoreClicksUntil = performance.now() + 400;
        // Leave the drawing interaction before adding so this click does not select.
        setTimeout(() => this.#finishDrawing(e.feature.getGeometry()), 0);
      });
      this.map.addInteraction(this.draw);
      // Snap must come after the interaction it serves.
      this.map.removeInteraction(this.snap);
      this.map.addInteraction(this.snap);
    }
    this.dispatchEvent(new CustomEvent('tool', { detail: { tool, hint: TOOL_HINTS[tool] } }));
  }

  /** Live size of the shape being drawn (length × width, area, direction). */
  #measure(geom) {
    const box = document.getElementById('map-measure');
    if (!box) return;
    const text = sketchText(geom, this.tool);
    box.hidden = text === null;
    box.textContent = text ?? '';
  }

  #finishDrawing(geometry) {
    const ring = geometry.getCoordinates()[0] || [];
    const distinct = new Set(ring.map(([x, y]) => `${x.toFixed(6)},${y.toFixed(6)}`));
    if (distinct.size < 3) {
      this.setTool('select');
      this.dispatchEvent(new CustomEvent('problem', { detail: { text: 'Nothing drawn: the shape has no area.' } }));
      return;
    }
    const label = this.lastLabel || 'unlabeled';
    const f = this.doc.addFootprint(new Polygon(geometry.getCoordinates()), label);
    this.undo.commit();
    this.setTool('select');
    this.select(f);
    this.dispatchEvent(new CustomEvent('drawn', { detail: { feature: f } }));
  }

  /** Cancel the drawing in progress, if any. */
  cancelDrawing() {
    if (this.draw && this.drawing) {
      this.draw.abortDrawing();
      this.drawing = false;
      this.#measure(null);
      return true;
    }
    return false;
  }

  #selectionChanged() {
    const features = this.selection.getArray().slice();
    this.dispatchEvent(new CustomEvent('selection', { detail: { feature: features[0] || null, features } }));
  }

  select(feature) {
    this.setSelection(feature ? [feature] : []);
  }

  setSelection(features) {
    this.selection.clear();
    for (const f of features) if (f) this.selection.push(f);
    this.#selectionChanged();
  }

  /** Add a footprint to the selection, or take it out. */
  toggle(feature) {
    if (this.selection.getArray().includes(feature)) this.selection.remove(feature);
    else this.selection.push(feature);
    this.#selectionChanged();
  }

  #boxSelect(extent) {
    const inBox = this.doc.source.getFeatures().filter((f) => extentsIntersect(extent, f.getGeometry().getExtent()) && f.getGeometry().intersectsExtent(extent));
    const keep = this.selection.getArray().filter((f) => !inBox.includes(f));
    this.setSelection([...keep, ...inBox]);
  }

  selected() {
    return this.selection.item(0) || null;
  }

  selectedAll() {
    return this.selection.getArray().slice();
  }

  /** Re-find the selection by id after the document was rebuilt (undo, reload). */
  reselect() {
    const ids = this.selectedAll().map((f) => f.get('props')?.id);
    this.setSelection(ids.map((id) => (id ? this.doc.byId(id) : null)).filter(Boolean));
  }

  deleteSelected() {
    const fs = this.selectedAll();
    if (!fs.length || !this.#geometryAllowed()) return false;
    this.select(null);
    this.doc.remove(fs);
    this.undo.commit();
    return true;
  }

  /** One relabel for the whole selection (one undo step). */
  relabelSelected(label) {
    const fs = this.selectedAll();
    label = label.trim();
    if (!fs.length || !label) return false;
    this.lastLabel = label;
    const changing = fs.filter((f) => f.get('props').label !== label);
    if (!changing.length) return false;
    this.doc.setLabel(changing, label);
    this.undo.commit();
    return true;
  }

  /**
   * Change the selected footprints' geometries with `fn(geometry)` (in place), as one undo
   * step. Throws (and changes nothing) when fn throws for any of them.
   */
  transformSelected(fn) {
    const fs = this.selectedAll();
    if (!fs.length || !this.#geometryAllowed()) return false;
    const next = fs.map((f) => {
      const g = f.getGeometry().clone();
      return fn(g, f) || g;
    });
    fs.forEach((f, i) => f.setGeometry(next[i]));
    this.doc.geometryChanged();
    this.undo.commit();
    this.reselect();
    return true;
  }

  /**
   * Add footprints (copies, split faces) as one undo step, optionally removing others;
   * `specs` are {geometry, label, props?}. The new footprints become the selection.
   */
  addFootprints(specs, { remove = [] } = {}) {
    if (!this.#geometryAllowed()) return [];
    if (remove.length) this.doc.remove(remove);
    const added = specs.map((s) => this.doc.addFootprint(s.geometry, s.label, s.props, s.members));
    this.undo.commit();
    this.setSelection(added);
    return added;
  }

  renameLabel(from, to) {
    to = to.trim();
    if (!to || from === to) return 0;
    const n = this.doc.renameLabel(from, to);
    this.undo.commit();
    if (this.lastLabel === from) this.lastLabel = to;
    return n;
  }

  doUndo() {
    this.cancelDrawing();
    if (this.undo.undo()) this.reselect();
  }

  doRedo() {
    this.cancelDrawing();
    if (this.undo.redo()) this.reselect();
  }

  #committed() {
    if (this.gesture.multi) {
      // A two-finger gesture never edits: put back what the first finger may have moved.
      if (this.doc.undoState() !== this.undo.present) {
        this.doc.restoreUndoState(this.undo.present);
        this.reselect();
      }
      return;
    }
    this.doc.geometryChanged();
    this.undo.commit();
  }
}
