// The selected-footprints panel: id, label (pick one from the palette of the map's labels,
// or type a new one) applied to every selected footprint at once, size and direction,
// the other properties a footprint carries (kept on save), and the store edits: rotate,
// square up, duplicate, a row of copies ("array"), split a gondola into its two faces,
// zoom to, delete. The same actions open from a long press or a right-click on the map.

import Polygon from 'ol/geom/Polygon.js';
import MultiPolygon from 'ol/geom/MultiPolygon.js';
import { getCenter } from 'ol/extent.js';
import { $, el, filterByLabel } from '../util/dom.js';
import { labelColor } from '../util/colors.js';
import { orientedBox, squareUp, splitFaces, describeRing, openRing } from '../util/geom.js';
import { notify } from '../util/messages.js';

const close = (ring) => [...ring, ring[0]];
const polygonsOf = (g) => (g.getType() === 'Polygon' ? [g.getCoordinates()] : g.getCoordinates());
const allPoints = (features) => features.flatMap((f) => polygonsOf(f.getGeometry()).flatMap((p) => openRing(p[0])));

/** A footprint's label and its other properties but the id (a copy or a face gets a fresh one). */
function labelAndExtra(f) {
  const { label, ...extra } = f.get('props');
  delete extra.id;
  return { label, extra };
}

/** Aisle left between a footprint and its duplicate, and between the rows of an array. */
const DUPLICATE_GAP_M = 0.5;
const ARRAY_AISLE_M = 1.2;

export class FootprintPanel extends EventTarget {
  /**
   * @param {import('../editing/editor.js').Editor} editor
   * @param {import('../map/view.js').MapView} view
   * @param {import('../model/footprint_doc.js').FootprintDoc} doc
   */
  constructor(editor, view, doc) {
    super();
    this.editor = editor;
    this.view = view;
    this.doc = doc;
    this.form = $('footprint-form');
    this.empty = $('footprint-empty');
    this.idBox = $('footprint-id');
    this.label = $('footprint-label');
    this.extra = $('footprint-extra');
    this.palette = $('label-palette');
    this.paletteSearch = $('palette-search');
    // Typing narrows the palette (a supermarket has a hundred labels and more); Enter
    // takes the first label left.
    this.paletteSearch.addEventListener('input', () => filterByLabel(this.paletteSearch, [...this.palette.children]));
    this.paletteSearch.addEventListener('keydown', (e) => {
      if (e.key !== 'Enter') return;
      e.preventDefault();
      [...this.palette.children].find((b) => !b.hidden)?.click();
    });
    this.menu = $('context-menu');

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
    for (const b of this.form.querySelectorAll('[data-action]')) b.addEventListener('click', () => this.act(b.dataset.action));
    $('footprint-delete').addEventListener('click', () => this.act('delete'));
    $('footprint-zoom').addEventListener('click', () => {
      const fs = editor.selectedAll();
      if (fs.length === 1) view.fitFeature(fs[0]);
      else if (fs.length) view.fit(fs.reduce((e, f) => extendExtent(e, f.getGeometry().getExtent()), [Infinity, Infinity, -Infinity, -Infinity]));
    });
    editor.addEventListener('selection', () => this.render());
    editor.addEventListener('drawn', () => {
      // A new footprint: ask for its label right away (a tablet shows the palette instead
      // of popping up its keyboard).
      this.render();
      if (!document.body.classList.contains('touch')) {
        this.label.focus();
        this.label.select();
      }
    });
    editor.addEventListener('action', (e) => this.act(e.detail.action));
    editor.addEventListener('context', (e) => this.openMenu(e.detail.x, e.detail.y));
    editor.addEventListener('escape', () => this.closeMenu());
    document.addEventListener('pointerdown', (e) => {
      if (!this.menu.hidden && !this.menu.contains(e.target)) this.closeMenu();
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

  /** Run one of the store edits on the selection; problems become messages. */
  act(action) {
    const fs = this.editor.selectedAll();
    this.closeMenu();
    if (!fs.length) return;
    try {
      switch (action) {
        case 'rotate-ccw':
        case 'rotate-cw':
        case 'rotate-90': {
          const deg = action === 'rotate-90' ? 90 : Number($('fp-rotate-deg').value);
          if (!Number.isFinite(deg) || deg === 0) throw new Error('give the rotation in degrees (not 0)');
          const rad = ((action === 'rotate-cw' ? -1 : 1) * deg * Math.PI) / 180;
          const center = this.#center(fs);
          this.editor.transformSelected((g) => g.rotate(rad, center));
          break;
        }
        case 'square':
          this.editor.transformSelected((g) => squareGeometry(g));
          break;
        case 'duplicate': {
          const box = orientedBox(allPoints(fs));
          const step = box.width + DUPLICATE_GAP_M;
          this.#copies(fs, [across(box, step)], 1);
          break;
        }
        case 'array': {
          const count = Math.round(Number($('fp-array-count').value));
          if (!Number.isFinite(count) || count < 2 || count > 200) throw new Error('a row has 2 to 200 footprints (this one included)');
          const box = orientedBox(allPoints(fs));
          const along = $('fp-array-dir').value === 'along';
          const spacingText = $('fp-array-spacing').value.trim();
          const spacing = spacingText === '' ? (along ? box.length : box.width) + ARRAY_AISLE_M : Number(spacingText);
          if (!Number.isFinite(spacing) || spacing === 0) throw new Error('give the spacing in metres (not 0)');
          const unit = along ? [Math.cos(box.angle), Math.sin(box.angle)] : [-Math.sin(box.angle), Math.cos(box.angle)];
          this.#copies(fs, [[unit[0] * spacing, unit[1] * spacing]], count - 1);
          break;
        }
        case 'split': {
          if (fs.length !== 1) throw new Error('select one footprint to split');
          const f = fs[0];
          const g = f.getGeometry();
          if (g.getType() !== 'Polygon' || g.getCoordinates().length !== 1)
            throw new Error('only a polygon without holes can be split into faces');
          const faces = splitFaces(g.getCoordinates()[0]);
          const { label, extra } = labelAndExtra(f);
          const added = this.editor.addFootprints(
            faces.map((ring) => ({ geometry: new Polygon([close(ring)]), label, props: extra })),
            { remove: [f] },
          );
          if (added.length !== 2) break;
          // The second face is selected on its own: one tap on the palette labels it.
          this.editor.select(added[1]);
          this.dispatchEvent(new Event('show'));
          notify(`Split into two faces labelled “${label}”: pick the label of the highlighted face.`, 'ok');
          break;
        }
        case 'relabel':
          this.dispatchEvent(new Event('show'));
          break;
        case 'array-form':
          this.dispatchEvent(new Event('show'));
          $('fp-array-box').open = true;
          break;
        case 'delete':
          this.editor.deleteSelected();
          break;
        default:
          throw new Error(`unknown action ${action}`);
      }
    } catch (e) {
      notify(`${actionName(action)}: ${e.message}`, 'error');
    }
  }

  #center(fs) {
    const e = fs.reduce((acc, f) => extendExtent(acc, f.getGeometry().getExtent()), [Infinity, Infinity, -Infinity, -Infinity]);
    return getCenter(e);
  }

  /** `times` copies of the footprints, the k-th moved by k·step; one undo step. */
  #copies(fs, [step], times) {
    const specs = [];
    for (let k = 1; k <= times; k++) {
      for (const f of fs) {
        const g = f.getGeometry().clone();
        g.translate(step[0] * k, step[1] * k);
        const { label, extra } = labelAndExtra(f);
        specs.push({ geometry: g, label, props: extra, members: f.get('members') });
      }
    }
    this.editor.addFootprints(specs);
  }

  openMenu(x, y) {
    const fs = this.editor.selectedAll();
    if (!fs.length) return;
    const item = (action, text) => {
      const b = el('button', { type: 'button', role: 'menuitem', 'data-testid': `ctx-${action}` }, text);
      b.addEventListener('click', () => this.act(action));
      return b;
    };
    const what = fs.length === 1 ? `“${fs[0].get('props').label}”` : `${fs.length} footprints`;
    const labelOnly = document.body.dataset.role === 'label';
    this.menu.replaceChildren(
      ...[
        el('div', { class: 'title' }, what),
      item('relabel', 'Label…'),
      ...(labelOnly
        ? []
        : [
            item('duplicate', 'Duplicate'),
            item('array-form', 'Row of copies…'),
            item('rotate-90', 'Rotate 90°'),
            item('square', 'Square up'),
            fs.length === 1 ? item('split', 'Split into 2 faces') : null,
            item('delete', 'Delete'),
          ]),
      ].filter(Boolean),
    );
    this.menu.hidden = false;
    const r = this.menu.getBoundingClientRect();
    this.menu.style.left = `${Math.max(4, Math.min(x, innerWidth - r.width - 4))}px`;
    this.menu.style.top = `${Math.max(4, Math.min(y, innerHeight - r.height - 4))}px`;
  }

  closeMenu() {
    this.menu.hidden = true;
  }

  render() {
    const fs = this.editor.selectedAll();
    const f = fs[0];
    this.form.hidden = !f;
    this.empty.hidden = !!f;
    $('footprint-count').textContent = fs.length > 1 ? `${fs.length} selected` : '';
    $('footprint-count').dataset.count = String(fs.length);
    if (!f) return;
    const labels = new Set(fs.map((g) => g.get('props').label ?? ''));
    const common = labels.size === 1 ? [...labels][0] : '';
    $('footprint-id-row').hidden = fs.length > 1;
    this.idBox.textContent = f.get('props').id;
    if (document.activeElement !== this.label) this.label.value = common;
    this.label.placeholder = labels.size > 1 ? `${labels.size} different labels: pick one for all` : 'pick or type a label';
    this.form.querySelector('[data-testid=fp-split]').hidden = fs.length !== 1;

    // The palette: every label of the map, one tap relabels the whole selection.
    this.palette.replaceChildren(
      ...[...this.doc.labelCounts().keys()].map((label) => {
        const b = el(
          'button',
          { type: 'button', class: label === common ? 'current' : '', 'data-testid': 'palette-label', 'data-label': label, title: `Label the selection “${label}”` },
          el('span', { class: 'swatch', style: `background:${labelColor(label, 0.7)};border-color:${labelColor(label)}` }),
          label,
        );
        b.addEventListener('click', () => {
          this.editor.relabelSelected(label);
          this.render();
        });
        return b;
      }),
    );
    filterByLabel(this.paletteSearch, [...this.palette.children]);

    const box = orientedBox(allPoints(fs));
    const area = fs.reduce((a, g) => a + g.getGeometry().getArea(), 0);
    const size = $('footprint-size');
    size.textContent =
      fs.length === 1
        ? describeRing(polygonsOf(f.getGeometry())[0][0])
        : `${fs.length} footprints · ${box.length.toFixed(2)} m × ${box.width.toFixed(2)} m overall · ${area.toFixed(2)} m²`;
    size.dataset.length = box.length.toFixed(3);
    size.dataset.width = box.width.toFixed(3);
    size.dataset.area = area.toFixed(3);
    const along = $('fp-array-dir').value === 'along';
    $('fp-array-spacing').placeholder = `${((along ? box.length : box.width) + ARRAY_AISLE_M).toFixed(2)} (fits an aisle of ${ARRAY_AISLE_M} m)`;

    if (fs.length > 1) {
      this.extra.replaceChildren();
      return;
    }
    const props = f.get('props') || {};
    const other = Object.entries(props).filter(([k]) => k !== 'id' && k !== 'label');
    const members = Object.entries(f.get('members') || {});
    this.extra.replaceChildren(
      ...other.map(([k, v]) => el('div', { class: 'row' }, el('span', { class: 'key' }, k), el('code', {}, JSON.stringify(v)))),
      ...members.map(([k, v]) => el('div', { class: 'row' }, el('span', { class: 'key' }, `(${k})`), el('code', {}, JSON.stringify(v)))),
    );
    const g = f.getGeometry();
    const vertices = polygonsOf(g).reduce((n, p) => n + p[0].length - 1, 0);
    this.extra.append(el('div', { class: 'row muted' }, `${g.getType()} · ${vertices} vertices · ${g.getArea().toFixed(2)} m²`));
  }
}

function extendExtent(a, b) {
  return [Math.min(a[0], b[0]), Math.min(a[1], b[1]), Math.max(a[2], b[2]), Math.max(a[3], b[3])];
}

/** The step that moves a copy `d` metres across the long side of `box`. */
function across(box, d) {
  return [-Math.sin(box.angle) * d, Math.cos(box.angle) * d];
}

function squareGeometry(g) {
  const square = (poly) => poly.map((ring) => close(squareUp(ring)));
  return g.getType() === 'Polygon' ? new Polygon(square(g.getCoordinates())) : new MultiPolygon(g.getCoordinates().map(square));
}

function actionName(action) {
  return (
    {
      'rotate-ccw': 'Rotate',
      'rotate-cw': 'Rotate',
      'rotate-90': 'Rotate',
      square: 'Square up',
      duplicate: 'Duplicate',
      array: 'Row of copies',
      split: 'Split',
      delete: 'Delete',
    }[action] || action
  );
}
