// The localize panel's input: what the user gives the localization — a demo frame (its
// recorded detections, scan, images and ground truth), camera images dropped or chosen per
// slot (one slot per rig camera), and the labels excluded from recognition (the ablation;
// part of the undo history).

import { api, ApiError } from '../../api.js';
import { $, el, filterByLabel } from '../../util/dom.js';

const IMAGE_RE = /\.(png|jpe?g)$/i;

export class LocalizeInput {
  /**
   * @param {import('../../model/map_document.js').MapDocument} mapDocument
   * @param {import('../../model/footprint_doc.js').FootprintDoc} doc
   * @param {(text: string) => void} onError shows a problem to the operator
   */
  constructor(mapDocument, doc, onError) {
    this.mapDocument = mapDocument;
    this.doc = doc;
    this.onError = onError;
    /** The map's sample frames, and the one chosen (or null). */
    this.frames = [];
    this.frame = null;
    /** Uploaded camera images ({file, url}), one slot per rig camera. */
    this.images = [];
    // A supermarket has a hundred labels and more: typing narrows the ablation list.
    $('loc-exclude-search').addEventListener('input', () => this.#filterExcludes());
  }

  get cameras() {
    return this.mapDocument.map?.rig?.cameras || [{ name: 'camera 0' }, { name: 'camera 1' }, { name: 'camera 2' }];
  }

  /** A map was opened: no images, its exclusions and sample frames (none chosen). */
  async reset(map) {
    this.images = [];
    this.renderExcludes();
    this.renderSlots();
    try {
      this.frames = await api.frames(map.name);
    } catch (e) {
      this.frames = [];
      this.onError(`Could not list the sample frames — ${e instanceof ApiError ? e.describe() : e.message}`);
    }
    const select = $('loc-frame');
    select.replaceChildren(
      el('option', { value: '' }, this.frames.length ? '— none —' : '— no sample frames —'),
      ...this.frames.map((f) => el('option', { value: f.id }, `${f.id}${f.pose ? ' (ground truth known)' : ''}`)),
    );
    this.selectFrame('');
  }

  selectFrame(id) {
    this.frame = this.frames.find((f) => f.id === id) || null;
    $('loc-frame').value = this.frame?.id ?? '';
    $('loc-detections').value = this.frame?.detections ? JSON.stringify(this.frame.detections) : '';
    $('loc-use-scan').disabled = !this.frame?.scan;
    this.renderSlots();
  }

  /** Thumbnail URL per camera: an uploaded image, else the frame's image for it, else null. */
  thumbs() {
    return this.cameras.map((cam, i) => {
      if (this.images[i]) return this.images[i].url;
      return this.frameImage(i, cam.name);
    });
  }

  /** The chosen frame's image for camera `i` (named `name`), as a URL, or null. */
  frameImage(i, name) {
    const f = this.frame;
    if (!f) return null;
    const images = (f.files || []).filter((n) => IMAGE_RE.test(n));
    const stem = (n) => n.replace(IMAGE_RE, '').toLowerCase();
    const wanted = [`image${i}`, `cam${i}`, `camera${i}`, `camera_${i}`, `${i}`, String(name).toLowerCase()];
    const hit = images.find((n) => wanted.includes(stem(n))) || (images.length === this.cameras.length ? images[i] : null);
    return hit ? api.frameFileUrl(this.mapDocument.name, f.id, hit) : null;
  }

  // ---- image upload ----------------------------------------------------------------------

  setupDrop() {
    const zone = $('loc-drop');
    zone.addEventListener('dragover', (e) => {
      e.preventDefault();
      zone.classList.add('over');
    });
    zone.addEventListener('dragleave', () => zone.classList.remove('over'));
    zone.addEventListener('drop', (e) => {
      e.preventDefault();
      zone.classList.remove('over');
      const slot = Number(e.target.closest('[data-slot]')?.dataset.slot ?? 0);
      this.#addFiles([...(e.dataTransfer?.files || [])], slot);
    });
  }

  /** Put files into the slots from `start` on (several files fill consecutive slots by name). */
  #addFiles(files, start) {
    const imgs = files.filter((f) => f.type.startsWith('image/') || IMAGE_RE.test(f.name));
    if (!imgs.length) return;
    imgs.sort((a, b) => a.name.localeCompare(b.name, undefined, { numeric: true }));
    const next = this.images.slice();
    if (imgs.length >= this.cameras.length) start = 0;
    imgs.slice(0, this.cameras.length).forEach((file, k) => {
      const i = (start + k) % this.cameras.length;
      if (next[i]) URL.revokeObjectURL(next[i].url);
      next[i] = { file, url: URL.createObjectURL(file) };
    });
    this.setImages(next);
  }

  setImages(images) {
    if (!images.length) for (const im of this.images) if (im) URL.revokeObjectURL(im.url);
    this.images = images;
    this.renderSlots();
  }

  renderSlots() {
    const box = $('loc-slots');
    const thumbs = this.thumbs();
    box.replaceChildren(
      ...this.cameras.map((cam, i) => {
        const input = el('input', { type: 'file', accept: 'image/png,image/jpeg', multiple: true, hidden: true, 'data-testid': `loc-image-${i}` });
        input.addEventListener('change', () => {
          this.#addFiles([...input.files], i);
          input.value = '';
        });
        const img = thumbs[i] ? el('img', { src: thumbs[i], alt: `${cam.name} camera image` }) : el('span', { class: 'placeholder' }, 'no image');
        const slot = el(
          'label',
          { class: `slot${this.images[i] ? ' filled' : ''}`, 'data-slot': i, 'data-testid': `loc-slot-${i}`, title: `Image for camera ${i} (${cam.name}): click or drop` },
          img,
          el('span', { class: 'slot-name' }, `${i} · ${cam.name}`),
          el('span', { class: 'slot-file muted' }, this.images[i]?.file.name ?? (thumbs[i] ? 'frame image' : '')),
          input,
        );
        return slot;
      }),
    );
    const uploaded = this.images.filter(Boolean).length;
    $('loc-clear-images').hidden = uploaded === 0;
    $('loc-drop').dataset.images = String(uploaded);
  }

  // ---- the ablation: labels excluded from recognition ------------------------------------

  renderExcludes() {
    const box = $('loc-exclude');
    const was = new Set(this.doc.excluded);
    const labels = [...this.doc.labelCounts().keys()];
    box.replaceChildren(
      ...labels.map((l) => {
        const input = el('input', { type: 'checkbox', 'data-testid': 'exclude-checkbox', 'data-label': l, value: l, checked: was.has(l) });
        input.addEventListener('change', () => {
          const ticked = [...document.querySelectorAll('#loc-exclude input:checked')].map((i) => i.value);
          this.doc.setExcluded(ticked);
          this.mapDocument.undo.commit();
        });
        return el('label', { class: 'exclude', 'data-label': l }, input, ' ', l);
      }),
    );
    this.#filterExcludes();
    this.#renderExcludeCount();
  }

  /** Show the labels matching the search; the hidden ones keep their ticks. */
  #filterExcludes() {
    const items = [...$('loc-exclude').children];
    const shown = filterByLabel($('loc-exclude-search'), items);
    $('loc-exclude-empty').hidden = shown > 0 || items.length === 0;
  }

  /** The labels dropped from recognition that this panel offers. */
  excluded() {
    const offered = new Set([...document.querySelectorAll('#loc-exclude input')].map((i) => i.value));
    return this.doc.excluded.filter((l) => offered.has(l));
  }

  #renderExcludeCount() {
    const n = this.excluded().length;
    $('loc-exclude-count').textContent = n ? `(${n} excluded)` : '';
  }
}
