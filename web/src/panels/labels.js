// The label panel: every label with its footprint count, a search box, click to
// highlight a label's footprints on the map, and rename a label everywhere.

import { labelColor } from '../util/colors.js';
import { el } from '../util/dom.js';

export class LabelPanel extends EventTarget {
  /**
   * @param {import('../model/footprint_doc.js').FootprintDoc} doc
   * @param {import('../map/view.js').MapView} view
   * @param {import('../editing/editor.js').Editor} editor
   */
  constructor(doc, view, editor) {
    super();
    this.doc = doc;
    this.view = view;
    this.editor = editor;
    this.list = document.getElementById('label-list');
    this.search = document.getElementById('label-search');
    this.total = document.getElementById('label-total');
    this.datalist = document.getElementById('label-options');
    this.renaming = null;
    this.search.addEventListener('input', () => this.render());
    doc.addEventListener('change', () => this.render());
    this.render();
  }

  highlight(label) {
    this.view.setHighlight(label);
    this.render();
  }

  render() {
    const counts = this.doc.labelCounts();
    if (this.view.highlightLabel !== null && !counts.has(this.view.highlightLabel)) this.view.setHighlight(null);
    const q = this.search.value.trim().toLowerCase();
    const footprints = [...counts.values()].reduce((a, b) => a + b, 0);
    this.total.textContent = `${counts.size} labels · ${footprints} footprints`;
    this.total.dataset.labels = String(counts.size);
    this.total.dataset.footprints = String(footprints);

    this.datalist.replaceChildren(...[...counts.keys()].map((l) => el('option', { value: l })));

    const rows = [];
    for (const [label, count] of counts) {
      if (q && !label.toLowerCase().includes(q)) continue;
      rows.push(this.renaming === label ? this.#renameRow(label, count) : this.#row(label, count));
    }
    if (!rows.length) rows.push(el('li', { class: 'muted empty' }, counts.size ? 'No label matches.' : 'No footprints yet.'));
    this.list.replaceChildren(...rows);
    const input = this.list.querySelector('input.rename');
    if (input && document.activeElement !== input) {
      input.focus();
      input.select();
    }
  }

  #row(label, count) {
    const active = this.view.highlightLabel === label;
    const li = el(
      'li',
      { class: `label-row${active ? ' active' : ''}`, 'data-testid': 'label-row', 'data-label': label, title: 'Highlight on the map' },
      el('span', { class: 'swatch', style: `background:${labelColor(label, 0.7)};border-color:${labelColor(label)}` }),
      el('span', { class: 'name' }, label),
      el('span', { class: 'count', 'data-testid': 'label-count' }, String(count)),
      el(
        'button',
        { type: 'button', class: 'icon', 'data-testid': 'label-rename', title: `Rename “${label}” on every footprint` },
        '✎',
      ),
    );
    li.addEventListener('click', (e) => {
      if (e.target.closest('button')) {
        this.renaming = label;
        this.render();
        return;
      }
      this.highlight(active ? null : label);
    });
    return li;
  }

  #renameRow(label, count) {
    const input = el('input', { class: 'rename', 'data-testid': 'label-rename-input', value: label, list: 'label-options' });
    const done = (apply) => {
      if (this.renaming !== label) return;
      this.renaming = null;
      const to = input.value.trim();
      if (apply && to && to !== label) {
        const merging = this.doc.labelCounts().has(to);
        const n = this.editor.renameLabel(label, to);
        if (this.view.highlightLabel === label) this.view.setHighlight(to);
        this.dispatchEvent(
          new CustomEvent('renamed', { detail: { from: label, to, count: n, merged: merging } }),
        );
      }
      this.render();
    };
    input.addEventListener('keydown', (e) => {
      if (e.key === 'Enter') {
        e.preventDefault();
        done(true);
      } else if (e.key === 'Escape') {
        e.preventDefault();
        e.stopPropagation();
        done(false);
      }
    });
    input.addEventListener('blur', () => done(true));
    return el(
      'li',
      { class: 'label-row renaming', 'data-label': label },
      el('span', { class: 'swatch', style: `background:${labelColor(label, 0.7)}` }),
      input,
      el('span', { class: 'count' }, String(count)),
    );
  }
}
