// The localize panel: pick a demo frame or drop three camera images, choose the
// recognizer and options, run, and inspect the answer: heatmap overlay, estimate and
// ground-truth arrows, rays coloured by recognition, and per camera what it recognized
// versus what the map predicts at the estimate. Rerunning keeps the previous result, so an
// ablation (excluded labels) is compared side by side.
//
// The panel wires three parts together: the input (input.js: frame, images, exclusions),
// the request (request.js: built from the options and the input, and sent), and the
// result (result.js and the modules it draws with).

import { ApiError } from '../../api.js';
import { $ } from '../../util/dom.js';
import { LocalizeInput } from './input.js';
import { buildRequest, sendRequest } from './request.js';
import { LocalizeResult } from './result.js';

export class LocalizePanel {
  /**
   * @param {import('../../model/map_document.js').MapDocument} mapDocument
   * @param {import('../../map/view.js').MapView} view
   * @param {import('../../model/footprint_doc.js').FootprintDoc} doc
   */
  constructor(mapDocument, view, doc) {
    this.mapDocument = mapDocument;
    this.input = new LocalizeInput(mapDocument, doc, (text) => this.#error(text));
    this.result = new LocalizeResult(mapDocument, view, doc);

    mapDocument.addEventListener('loaded', (e) => this.#onMapLoaded(e.detail.map));
    mapDocument.addEventListener('saved', () => this.input.renderExcludes());
    // Exclusions are part of the undo history (the advisor's `drop`, a tick here).
    doc.addEventListener('change', (e) => {
      if (e.detail.kind === 'exclude' || e.detail.kind === 'restore') this.input.renderExcludes();
    });
    $('loc-frame').addEventListener('change', () => this.input.selectFrame($('loc-frame').value));
    $('loc-run').addEventListener('click', () => this.run());
    $('loc-clear-images').addEventListener('click', () => this.input.setImages([]));
    $('loc-opacity').addEventListener('input', () => this.result.applyOpacity());
    $('loc-rays').addEventListener('change', () => this.result.showOnMap());
    $('loc-recognizer').addEventListener('change', () => this.input.renderSlots());
    this.input.setupDrop();
  }

  async #onMapLoaded(map) {
    this.result.reset(map);
    this.#error(null);
    await this.input.reset(map);
  }

  /** Localize with the options and input chosen; the answer becomes this run. */
  async run() {
    let req;
    try {
      req = buildRequest(this.input);
    } catch (e) {
      this.#error(e.message);
      return;
    }
    this.#error(null);
    const button = $('loc-run');
    const busy = $('loc-busy');
    button.disabled = true;
    busy.hidden = false;
    const started = performance.now();
    const tick = setInterval(() => (busy.textContent = `running… ${((performance.now() - started) / 1000).toFixed(1)} s`), 100);
    const thumbs = this.input.thumbs();
    try {
      const result = await sendRequest(this.mapDocument.name, req);
      this.result.add({
        result,
        thumbs,
        frame: this.input.frame?.id ?? null,
        recognizer: req.recognizer,
        excluded: result.exclude_labels || req.opts.exclude_labels || [],
        excludeMode: result.exclude_mode || 'unlabel',
      });
    } catch (e) {
      let text = e instanceof ApiError ? e.describe() : e.message;
      if (e instanceof ApiError && e.status === 503) text = `The server is busy (${e.describe()}). Try again in a moment.`;
      this.#error(text, e instanceof ApiError ? e.status : 0);
    } finally {
      clearInterval(tick);
      button.disabled = false;
      busy.hidden = true;
      busy.textContent = 'running…';
    }
  }

  #error(text, status = 0) {
    const box = $('loc-error');
    box.hidden = !text;
    box.textContent = text || '';
    box.dataset.status = String(status || '');
  }
}
