// The selected-footprint panel: id, label (pick an existing one or type a new one),
// the other properties it carries (kept on save), zoom to and delete.

import { $, el } from './dom.js';

export class FootprintPanel {
  /**
   * @param {import('./editing.js').Editor} editor
   * @param {import('./mapview.js').MapView} view
   * @param {import('./doc.js').FootprintDoc} doc
   */
  constructor(editor, view, doc) {
    this.editor = editor;
    this.view = view;
    this.form = $('footprint-form');
    this.empty = $('footprint-empty');
    this.idBox = $('footprint-id');
    this.label = $('footprint-label');
    this.extra = $('footprint-extra');

    this.form.addEventListener('submit', (e) => {
      e.preventDefault();
      this.apply();
      // Back to the map so the editing shortcuts (Ctrl+Z, Delete, …) act right away.
      if (this.label.value.trim()) document.getElementById('map').focus();
    });
    // Leaving the field after typing applies too (Enter applies at once).
    this.label.addEventListener('change', () => {
      if (this.label.value.trim()) this.apply();
    });
    this.label.addEventListener('keydown', (e) => {
      if (e.key === 'Escape') {
        e.preventDefault();
        this.render();
        this.label.blur();
      }
    });
    $('footprint-delete').addEventListener('click', () => editor.deleteSelected());
    $('footprint-zoom').addEventListener('click', () => {
      const f = editor.selected();
      if (f) view.fitFeature(f);
    });
    editor.addEventListener('selection', () => this.render());
    editor.addEventListener('drawn', () => {
      // A new footprint: ask for its label right away.
      this.render();
      this.label.focus();
      this.label.select();
    });
    doc.addEventListener('change', () => {
      if (document.activeElement !== this.label) this.render();
    });
    this.render();
  }

  apply() {
    const value = this.label.value.trim();
    if (!value) {
      this.label.setCustomValidity('a footprint needs a label');
      this.label.reportValidity();
      return;
    }
    this.label.setCustomValidity('');
    this.editor.relabelSelected(value);
    this.render();
  }

  render() {
    const f = this.editor.selected();
    this.form.hidden = !f;
    this.empty.hidden = !!f;
    if (!f) return;
    const props = f.get('props') || {};
    this.idBox.textContent = props.id;
    this.label.value = props.label ?? '';
    const other = Object.entries(props).filter(([k]) => k !== 'id' && k !== 'label');
    const members = Object.entries(f.get('members') || {});
    this.extra.replaceChildren(
      ...other.map(([k, v]) => el('div', { class: 'row' }, el('span', { class: 'key' }, k), el('code', {}, JSON.stringify(v)))),
      ...members.map(([k, v]) => el('div', { class: 'row' }, el('span', { class: 'key' }, `(${k})`), el('code', {}, JSON.stringify(v)))),
    );
    const g = f.getGeometry();
    const rings = g.getType() === 'Polygon' ? [g.getCoordinates()] : g.getCoordinates();
    const vertices = rings.reduce((n, p) => n + p[0].length - 1, 0);
    this.extra.append(
      el('div', { class: 'row muted' }, `${g.getType()} · ${vertices} vertices · ${g.getArea().toFixed(2)} m²`),
    );
  }
}
