// Editing tools on the map view: select, move/insert/delete vertices, drag whole
// footprints, draw rectangles and polygons, snapping, delete, relabel, undo/redo and the
// keyboard shortcuts. Every finished edit commits one undo step.

import Draw, { createBox } from 'ol/interaction/Draw.js';
import Modify from 'ol/interaction/Modify.js';
import Snap from 'ol/interaction/Snap.js';
import Translate from 'ol/interaction/Translate.js';
import { altKeyOnly, singleClick } from 'ol/events/condition.js';
import { Style, Fill, Stroke, Circle as CircleStyle } from 'ol/style.js';

const TOOL_HINTS = {
  select:
    'Click a footprint to select it. Drag a vertex to move it, drag an edge to insert one, Alt+click or double-click a vertex to delete it, drag inside to move the whole footprint. Delete removes it.',
  rectangle: 'Click one corner, then the opposite corner. Esc cancels.',
  polygon: 'Click each vertex; double-click or click the first vertex to finish. Backspace removes the last vertex, Esc cancels.',
};

const drawStyle = new Style({
  fill: new Fill({ color: 'rgba(37, 99, 235, 0.15)' }),
  stroke: new Stroke({ color: '#2563eb', width: 2, lineDash: [6, 4] }),
  image: new CircleStyle({ radius: 5, fill: new Fill({ color: '#2563eb' }), stroke: new Stroke({ color: '#fff', width: 1.5 }) }),
});

const vertexStyle = new Style({
  image: new CircleStyle({ radius: 6, fill: new Fill({ color: '#ffffff' }), stroke: new Stroke({ color: '#111827', width: 2 }) }),
});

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

    this.translate = new Translate({ features: this.selection, hitTolerance: 2 });
    this.modify = new Modify({
      features: this.selection,
      pixelTolerance: 8,
      style: vertexStyle,
      deleteCondition: (e) => (altKeyOnly(e) && singleClick(e)) || e.type === 'dblclick',
    });
    this.snap = new Snap({ source: doc.source, pixelTolerance: 10, vertex: true, edge: true });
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
    this.map.addInteraction(this.translate);
    this.map.addInteraction(this.modify);
    this.map.addInteraction(this.snap);

    this.map.on('singleclick', (e) => {
      // The click that finished a drawing arrives late as a singleclick: not a selection.
      if (this.tool !== 'select' || performance.now() < this.ignoreClicksUntil) return;
      let hit = null;
      // Alt+click deletes a vertex of the selection (Modify): keep the selection as it is.
      if (e.originalEvent.altKey) return;
      this.map.forEachFeatureAtPixel(e.pixel, (f) => ((hit = f), true), {
        layerFilter: (l) => l === this.view.footprintLayer,
        hitTolerance: 2,
      });
      // Re-selecting the selected feature would reset Modify's vertex under the pointer.
      if (hit !== this.selected()) this.select(hit);
    });

    document.addEventListener('keydown', (e) => this.#onKey(e));
    this.setTool('select');
  }

  setSnapping(on) {
    this.snap.setActive(on);
  }

  setTool(tool) {
    if (this.draw) {
      this.map.removeInteraction(this.draw);
      this.draw = null;
    }
    this.drawing = false;
    this.tool = tool;
    const editing = tool === 'select';
    this.translate.setActive(editing);
    this.modify.setActive(editing);
    if (!editing) {
      this.select(null);
      this.draw = new Draw({
        source: null,
        type: tool === 'rectangle' ? 'Circle' : 'Polygon',
        geometryFunction: tool === 'rectangle' ? createBox() : undefined,
        style: drawStyle,
        stopClick: true,
      });
      this.draw.on('drawstart', () => (this.drawing = true));
      this.draw.on('drawabort', () => (this.drawing = false));
      this.draw.on('drawend', (e) => {
        this.drawing = false;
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

  #finishDrawing(geometry) {
    const label = this.lastLabel || 'unlabeled';
    const f = this.doc.addFootprint(geometry, label);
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
      return true;
    }
    return false;
  }

  select(feature) {
    this.selection.clear();
    if (feature) this.selection.push(feature);
    this.dispatchEvent(new CustomEvent('selection', { detail: { feature } }));
  }

  selected() {
    return this.selection.item(0) || null;
  }

  /** Re-find the selection by id after the document was rebuilt (undo, reload). */
  reselect() {
    const f = this.selected();
    const id = f?.get('props')?.id;
    this.select(id ? this.doc.byId(id) : null);
  }

  deleteSelected() {
    const f = this.selected();
    if (!f) return false;
    this.select(null);
    this.doc.remove([f]);
    this.undo.commit();
    return true;
  }

  relabelSelected(label) {
    const f = this.selected();
    label = label.trim();
    if (!f || !label) return false;
    this.lastLabel = label;
    if (f.get('props').label === label) return false;
    this.doc.setLabel([f], label);
    this.undo.commit();
    return true;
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
    } else if (e.key === 'Escape') {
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
      const tool = { v: 'select', r: 'rectangle', p: 'polygon' }[key];
      if (tool) this.setTool(tool);
    }
  }
}
