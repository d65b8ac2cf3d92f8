// The localize panel's result: the runs of this map (this one and the one before, for the
// ablation comparison), and the answer shown — its summary, the per-camera cards (under the
// map on a desktop), the comparison, and on the map the heatmap, rays, poses and legend.

import { api } from '../../api.js';
import { $ } from '../../util/dom.js';
import { summaryLines } from './summary.js';
import { cameraCards } from './cameras.js';
import { compareContents } from './compare.js';
import { legendItems } from './legend.js';

export class LocalizeResult {
  /**
   * @param {import('../../model/map_document.js').MapDocument} mapDocument
   * @param {import('../../map/view.js').MapView} view
   * @param {import('../../model/footprint_doc.js').FootprintDoc} doc
   */
  constructor(mapDocument, view, doc) {
    this.mapDocument = mapDocument;
    this.view = view;
    this.doc = doc;
    /** The last run and the one before: {result, thumbs, frame, recognizer, excluded, excludeMode}. */
    this.current = null;
    this.previous = null;
    /** Which of the two is on the map. */
    this.shown = 'current';
    /** The grid's image, for the comparison's small maps (null until it has loaded). */
    this.occupancy = null;
  }

  /** A map was opened: no runs, nothing shown; its grid image is fetched for the comparison. */
  reset(map) {
    this.current = this.previous = null;
    this.occupancy = null;
    if (map.grid) {
      const img = new Image();
      img.src = api.occupancyUrl(map.name);
      img.decode().then(
        () => {
          this.occupancy = img;
          this.#renderCompare();
        },
        () => {},
      );
    }
    $('loc-result').hidden = true;
    $('result-dock').hidden = true;
    $('map-legend').hidden = true;
  }

  /** A new run: it becomes this run, the one before it the previous, and it is shown. */
  add(run) {
    if (this.current) this.previous = this.current;
    this.current = run;
    this.shown = 'current';
    this.#render();
  }

  #render() {
    $('loc-result').hidden = false;
    $('result-dock').hidden = false;
    const run = this.current;
    // Extent rays can be shown when this run used extents.
    const select = $('loc-rays');
    for (const o of select.querySelectorAll('option[data-extents]')) o.hidden = !run.result.extents;
    if (!run.result.extents && select.value.startsWith('extents_')) select.value = 'estimate';
    else if (run.result.extents && select.value === 'estimate') select.value = 'extents_estimate';
    $('loc-summary').replaceChildren(...summaryLines(run));
    $('loc-cameras').replaceChildren(...cameraCards(run, this.view));
    this.#renderCompare();
    this.showOnMap();
  }

  applyOpacity() {
    const v = Number($('loc-opacity').value);
    $('loc-opacity-value').textContent = `${Math.round(v * 100)}%`;
    this.view.setHeatmapOpacity(v);
  }

  /** Draw the run shown on the map, with the rays chosen, and its legend. */
  showOnMap() {
    const previous = this.shown === 'previous' && this.previous;
    const run = previous ? this.previous : this.current;
    if (!run) return;
    const rayKind = $('loc-rays').value;
    this.view.showResult(run.result, rayKind);
    this.applyOpacity();
    const legend = $('map-legend');
    legend.hidden = false;
    legend.replaceChildren(...legendItems(run, previous ? 'previous' : 'current', rayKind.startsWith('extents_')));
  }

  #renderCompare() {
    const box = $('loc-compare');
    const contents = compareContents({
      current: this.current,
      previous: this.previous,
      shown: this.shown,
      grid: this.mapDocument.map?.grid,
      occupancy: this.occupancy,
      doc: this.doc,
      onShow: (which) => {
        this.shown = which;
        this.#renderCompare();
        this.showOnMap();
      },
    });
    box.hidden = !contents;
    box.replaceChildren(...(contents || []));
  }
}
