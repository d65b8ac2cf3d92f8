// The floor-plan backdrop: import a PNG/JPEG or a PDF page (More → Floor plan backdrop…), show it under
// the footprints, and align it by two or three point pairs: tap a point on the plan as it
// is shown now, then the map point where it belongs; the server fits the transform
// (2 pairs: rotation + scale + shift; 3: affine) and stores it in the map directory.

import { api, ApiError } from '../api.js';
import { $ } from '../util/dom.js';
import { notify } from '../util/messages.js';
import { isPdf, pdfPageToPng } from '../io/pdf.js';
import Feature from 'ol/Feature.js';
import Point from 'ol/geom/Point.js';
import LineString from 'ol/geom/LineString.js';
import VectorLayer from 'ol/layer/Vector.js';
import VectorSource from 'ol/source/Vector.js';
import { Style, Stroke, Fill, Text, Circle as CircleStyle } from 'ol/style.js';

const MAX_PAIRS = 3;

export class BackdropPanel {
  /**
   * @param {import('../model/map_document.js').MapDocument} mapDocument
   * @param {import('../map/view.js').MapView} view
   * @param {import('../editing/editor.js').Editor} editor
   */
  constructor(mapDocument, view, editor) {
    this.mapDocument = mapDocument;
    this.view = view;
    this.editor = editor;
    this.dialog = $('backdrop-dialog');
    this.aligning = null;
    this.markers = new VectorSource();
    view.map.addLayer(new VectorLayer({ source: this.markers, zIndex: 50 }));

    $('backdrop-button').addEventListener('click', () => this.open());
    $('backdrop-close').addEventListener('click', () => this.dialog.close());
    $('backdrop-file').addEventListener('change', (e) => this.upload(e.target.files?.[0]));
    $('backdrop-opacity').addEventListener('input', (e) => view.backdropLayer.setOpacity(Number(e.target.value)));
    $('backdrop-opacity').addEventListener('change', (e) => this.#saveOpacity(Number(e.target.value)));
    $('backdrop-show').addEventListener('change', (e) => view.backdropLayer.setVisible(e.target.checked && !!view.backdrop));
    $('backdrop-remove').addEventListener('click', () => this.remove());
    $('backdrop-align').addEventListener('click', () => this.startAlign());
    $('align-cancel').addEventListener('click', () => this.stopAlign());
    $('align-apply').addEventListener('click', () => this.applyAlign());
    view.map.on('singleclick', (e) => this.#alignTap(e.coordinate));
    mapDocument.addEventListener('loaded', (e) => this.#show(e.detail.map.backdrop));
  }

  #show(backdrop) {
    const name = this.mapDocument.name;
    if (backdrop?.error) notify(`map ${name}: the backdrop cannot be shown — ${backdrop.error}`, 'warn');
    this.view.setBackdrop(backdrop, `${api.backdropUrl(name)}?t=${Date.now()}`);
    if (this.view.backdrop) $('backdrop-opacity').value = String(this.view.backdrop.opacity ?? 0.5);
    this.#status();
  }

  #status() {
    const b = this.view.backdrop;
    $('backdrop-status').textContent = b
      ? `${b.image}: ${b.width} × ${b.height} px, ${b.pairs?.length ? `aligned by ${b.pairs.length} point pairs` : 'not aligned yet (fitted into the map)'}.`
      : 'No backdrop yet.';
    $('backdrop-align').disabled = !b;
    $('backdrop-remove').disabled = !b;
  }

  open() {
    this.#status();
    this.dialog.showModal();
  }

  async upload(file) {
    if (!file) return;
    try {
      // A PDF's first page is rendered here and stored as a PNG.
      let note = '';
      if (isPdf(file)) {
        const page = await pdfPageToPng(file, 1);
        note = ` (page 1 of ${page.pages} of the PDF)`;
        file = page.file;
      }
      const { backdrop } = await api.putBackdrop(this.mapDocument.name, file);
      this.#show(backdrop);
      notify(`Backdrop ${file.name} imported${note} (${backdrop.width} × ${backdrop.height} px). Align it by 2–3 points.`, 'ok');
    } catch (e) {
      notify(`Backdrop not imported — ${e instanceof ApiError ? e.describe() : e.message}`, 'error');
    } finally {
      $('backdrop-file').value = '';
    }
  }

  async remove() {
    if (!confirm('Remove the floor-plan backdrop of this map?')) return;
    try {
      await api.deleteBackdrop(this.mapDocument.name);
      this.#show(null);
    } catch (e) {
      notify(`Backdrop not removed — ${e instanceof ApiError ? e.describe() : e.message}`, 'error');
    }
  }

  async #saveOpacity(opacity) {
    const b = this.view.backdrop;
    if (!b || b.pairs.length < 2) {
      if (b) b.opacity = opacity;
      return;
    }
    try {
      const { backdrop } = await api.alignBackdrop(this.mapDocument.name, b.pairs, opacity);
      this.view.backdrop = backdrop;
    } catch (e) {
      notify(`Opacity not saved — ${e instanceof ApiError ? e.describe() : e.message}`, 'warn');
    }
  }

  startAlign() {
    this.dialog.close();
    this.editor.setTool('select');
    this.editor.select(null);
    this.editor.suspended = true;
    this.aligning = { pairs: [], pending: null };
    this.markers.clear();
    $('align-bar').hidden = false;
    this.#alignText();
  }

  stopAlign() {
    this.aligning = null;
    this.editor.suspended = false;
    this.markers.clear();
    $('align-bar').hidden = true;
  }

  #alignText() {
    const a = this.aligning;
    const n = a.pairs.length + 1;
    $('align-text').textContent = a.pending
      ? `Pair ${n}: now tap where that point is on the map.`
      : a.pairs.length >= MAX_PAIRS
        ? `${a.pairs.length} pairs: apply them.`
        : `Pair ${n}: tap a point on the floor plan (a corner, a column)${a.pairs.length >= 2 ? ', or apply' : ''}.`;
    $('align-apply').disabled = a.pairs.length < 2;
    $('align-bar').dataset.pairs = String(a.pairs.length);
    $('align-bar').dataset.pending = a.pending ? 'map' : 'image';
  }

  #alignTap(coordinate) {
    const a = this.aligning;
    if (!a || a.pairs.length >= MAX_PAIRS) return;
    if (!a.pending) {
      a.pending = { image: this.view.backdropPixelOf(coordinate), shown: coordinate };
      this.markers.addFeature(marker(coordinate, `${a.pairs.length + 1}`, '#f59e0b'));
    } else {
      a.pairs.push({ image: a.pending.image, map: coordinate });
      this.markers.addFeature(marker(coordinate, `${a.pairs.length}`, '#2563eb'));
      const line = new Feature({ geometry: new LineString([a.pending.shown, coordinate]) });
      line.setStyle(new Style({ stroke: new Stroke({ color: '#111827', width: 1.5, lineDash: [4, 4] }) }));
      this.markers.addFeature(line);
      a.pending = null;
    }
    this.#alignText();
  }

  async applyAlign() {
    const a = this.aligning;
    if (!a || a.pairs.length < 2) return;
    try {
      const { backdrop } = await api.alignBackdrop(this.mapDocument.name, a.pairs, Number($('backdrop-opacity').value));
      this.stopAlign();
      this.#show(backdrop);
      notify(`Backdrop aligned by ${backdrop.pairs.length} point pairs.`, 'ok');
    } catch (e) {
      notify(`Not aligned — ${e instanceof ApiError ? e.describe() : e.message}`, 'error');
    }
  }
}

function marker(coordinate, text, color) {
  const f = new Feature({ geometry: new Point(coordinate) });
  f.setStyle(
    new Style({
      image: new CircleStyle({ radius: 9, fill: new Fill({ color }), stroke: new Stroke({ color: '#fff', width: 2 }) }),
      text: new Text({ text, fill: new Fill({ color: '#fff' }), font: 'bold 11px system-ui, sans-serif' }),
    }),
  );
  return f;
}
