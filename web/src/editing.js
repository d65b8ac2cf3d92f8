// Editing tools on the map view: select, move/insert/delete vertices, drag whole
// footprints, draw rectangles and polygons, snapping, delete, relabel, undo/redo and the
// keyboard shortcuts. Every finished edit commits one undo step.

import Draw, { createBox } from 'ol/interaction/Draw.js';
import Modify from 'ol/interaction/Modify.js';
import Snap from 'ol/interaction/Snap.js';
import Translate from 'ol/interaction/Translate.js';
import DragBox from 'ol/interaction/DragBox.js';
import Polygon from 'ol/geom/Polygon.js';
import { altKeyOnly, singleClick, shiftKeyOnly, primaryAction } from 'ol/events/condition.js';
import { Style, Fill, Stroke, Circle as CircleStyle } from 'ol/style.js';
import { intersects as extentsIntersect } from 'ol/extent.js';
import { rectangleFrom3, describeRing, openRing } from './geom.js';

const TOOL_HINTS = {
  select:
    'Click to select (Shift+click or Shift+drag: several). Drag a vertex, an edge (new vertex) or the inside (move); Alt+click or double-click deletes a vertex; right-click for more.',
  rectangle: 'Click one corner, then the opposite corner. Esc cancels.',
  rotated: 'Click one end of a long side, then its other end (along the gondola), then a point on the opposite side. Esc cancels.',
  polygon: 'Click each vertex; double-click or click the first vertex to finish. Backspace removes the last vertex, Esc cancels.',
  multi: 'Selection mode: tap footprints to add or remove them; drag to select every footprint in a box.',
};

/** Touch screens get finger-sized handles and tolerances. */
export const TOUCH = typeof navigator !== 'undefined' && navigator.maxTouchPoints > 0;
const HANDLE_RADIUS = TOUCH ? 13 : 6;
const PIXEL_TOLERANCE = TOUCH ? 26 : 8;
const HIT_TOLERANCE = TOUCH ? 8 : 2;
const LONG_PRESS_MS = 550;
const LONG_PRESS_SLOP_PX = 10;

const drawStyle = new Style({
  fill: new Fill({ color: 'rgba(37, 99, 235, 0.15)' }),
  stroke: new Stroke({ color: '#2563eb', width: 2, lineDash: [6, 4] }),
  image: new CircleStyle({ radius: TOUCH ? 9 : 5, fill: new Fill({ color: '#2563eb' }), stroke: new Stroke({ color: '#fff', width: 1.5 }) }),
});

const vertexStyle = new Style({
  image: new CircleStyle({ radius: HANDLE_RADIUS, fill: new Fill({ color: 'rgba(255, 255, 255, 0.9)' }), stroke: new Stroke({ color: '#111827', width: 2 }) }),
});

/**
 * The touch gesture in progress: how many fingers are down, and whether it became a
 * two-finger gesture (pan/zoom) — which then never edits: edit interactions ignore its
 * moves, and an edit it started is rolled back.
 */
class Gesture {
  constructor() {
    this.pointers = new Map();
    this.multi = false;
    this.editing = false;
  }
}

/**
 * An edit interaction that lets touch downs through to pan/zoom (so a second finger can
 * pinch) and ignores every move of a two-finger gesture.
 */
function guarded(Base, gesture) {
  return class extends Base {
    handleDownEvent(e) {
      this.touchDown = e.originalEvent?.pointerType === 'touch';
      if (gesture.multi) return false;
      const handled = super.handleDownEvent(e);
      if (handled) gesture.editing = true;
      return handled;
    }
    handleDragEvent(e) {
      if (!gesture.multi) super.handleDragEvent(e);
    }
    handleUpEvent(e) {
      if (gesture.multi && this instanceof Draw) return false;
      return super.handleUpEvent(e);
    }
    stopDown(handled) {
      return this.touchDown ? false : super.stopDown(handled);
    }
  };
}

export class Editor extends EventTarget {
  /**
   * @param {import('./mapview.js').MapView} view
   * @param {import('./doc.js').FootprintDoc} doc
   * @param {import('./undo.js').UndoStack} undo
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

    this.#watchGestures();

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

    document.addEventListener('keydown', (e) => this.#onKey(e));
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

  /**
   * Count the fingers on the map (capture phase, before OpenLayers sees the event): a
   * second finger makes the gesture a pan/zoom; one finger held still is a long press,
   * which opens the context actions of the footprint under it.
   */
  #watchGestures() {
    const viewport = this.map.getViewport();
    const g = this.gesture;
    let press = null;
    const cancelPress = () => {
      if (press) clearTimeout(press.timer);
      press = null;
    };
    viewport.addEventListener(
      'pointerdown',
      (e) => {
        if (e.pointerType !== 'touch') {
          // A mouse or pen press after a pinch (hybrid devices) starts afresh.
          g.multi = false;
          g.editing = false;
          g.longPressed = false;
          return;
        }
        if (g.pointers.size === 0) {
          g.multi = false;
          g.editing = false;
          g.longPressed = false;
        }
        g.pointers.set(e.pointerId, [e.clientX, e.clientY]);
        if (g.pointers.size >= 2) {
          g.multi = true;
          // A pinch while drawing keeps the points placed so far and adds none (the
          // guarded Draw ignores this gesture's taps).
          cancelPress();
          return;
        }
        const rect = viewport.getBoundingClientRect();
        const pixel = [e.clientX - rect.left, e.clientY - rect.top];
        cancelPress();
        press = {
          start: [e.clientX, e.clientY],
          timer: setTimeout(() => {
            press = null;
            if (g.multi || this.drawing || !['select', 'multi'].includes(this.tool)) return;
            const hit = this.featureAt(pixel);
            if (!hit) return;
            g.longPressed = true;
            if (!this.selection.getArray().includes(hit)) this.select(hit);
            this.dispatchEvent(new CustomEvent('context', { detail: { x: e.clientX, y: e.clientY, feature: hit } }));
          }, LONG_PRESS_MS),
        };
      },
      true,
    );
    const moved = (e) => {
      if (e.pointerType !== 'touch' || !g.pointers.has(e.pointerId)) return;
      g.pointers.set(e.pointerId, [e.clientX, e.clientY]);
      if (press && Math.hypot(e.clientX - press.start[0], e.clientY - press.start[1]) > LONG_PRESS_SLOP_PX) cancelPress();
    };
    const lifted = (e) => {
      if (e.pointerType !== 'touch') return;
      g.pointers.delete(e.pointerId);
      cancelPress();
    };
    document.addEventListener('pointermove', moved, true);
    document.addEventListener('pointerup', lifted, true);
    document.addEventListener('pointercancel', lifted, true);
    // Right-click opens the same context actions with a mouse.
    viewport.addEventListener('contextmenu', (e) => {
      e.preventDefault();
      if (!['select', 'multi'].includes(this.tool)) return;
      const hit = this.featureAt(this.map.getEventPixel(e));
      if (!hit) return;
      if (!this.selection.getArray().includes(hit)) this.select(hit);
      this.dispatchEvent(new CustomEvent('context', { detail: { x: e.clientX, y: e.clientY, feature: hit } }));
    });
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
      const rotated = tool === 'rotated';
      this.draw = new (guarded(Draw, this.gesture))({
        source: null,
        type: tool === 'rectangle' ? 'Circle' : 'Polygon',
        geometryFunction: tool === 'rectangle' ? createBox() : rotated ? rotatedRectangle : undefined,
        maxPoints: rotated ? 3 : undefined,
        style: drawStyle,
        stopClick: true,
        condition: (e) => !this.gesture.multi && primaryAction(e),
      });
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
    const ring = geom ? openRing(geom.getCoordinates()[0] || []) : [];
    const distinct = ring.filter((p, i) => i === 0 || p[0] !== ring[i - 1][0] || p[1] !== ring[i - 1][1]);
    if (!geom || distinct.length < 2) {
      box.hidden = true;
      box.textContent = '';
      return;
    }
    let text = describeRing(distinct);
    if (this.tool === 'polygon' || (this.tool === 'rotated' && distinct.length === 2)) {
      // The edge being drawn.
      const a = distinct[distinct.length - 2];
      const b = distinct[distinct.length - 1];
      text = `edge ${Math.hypot(b[0] - a[0], b[1] - a[1]).toFixed(2)} m` + (distinct.length > 2 ? ` · ${text}` : '');
    }
    box.textContent = text;
    box.hidden = false;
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

  #onKey(e) {
    const t = e.target;
    const typing = t instanceof HTMLElement && (t.isContentEditable || ['INPUT', 'TEXTAREA', 'SELECT'].includes(t.tagName));
    if (document.querySelector('dialog[open]')) return;
    const mod = e.ctrlKey || e.metaKey;
    const key = e.key.toLowerCase();
    if (mod && key === 's') {
      e.preventDefault();
      this.dispatchEvent(new Event('save-request'));
      return;
    }
    if (typing) return; // inputs keep their own undo, Backspace and Escape
    if (mod && key === 'z') {
      e.preventDefault();
      if (e.shiftKey) this.doRedo();
      else this.doUndo();
    } else if (mod && key === 'y') {
      e.preventDefault();
      this.doRedo();
    } else if (mod && key === 'd') {
      e.preventDefault();
      this.dispatchEvent(new CustomEvent('action', { detail: { action: 'duplicate' } }));
    } else if (e.key === 'Escape') {
      this.dispatchEvent(new Event('escape'));
      if (!this.cancelDrawing()) {
        if (this.tool !== 'select') this.setTool('select');
        else this.select(null);
      }
    } else if (e.key === 'Backspace' && this.drawing && this.tool === 'polygon') {
      e.preventDefault();
      this.draw.removeLastPoint();
    } else if ((e.key === 'Delete' || e.key === 'Backspace') && this.selected()) {
      e.preventDefault();
      this.deleteSelected();
    } else if (!mod && !e.altKey) {
      const tool = { v: 'select', r: 'rectangle', o: 'rotated', p: 'polygon', m: 'multi' }[key];
      if (tool) this.setTool(tool);
    }
  }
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
