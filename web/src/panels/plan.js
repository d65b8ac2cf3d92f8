// The store-plan import (More → Import store plan (CSV)…): choose a CSV exported from a
// planogram or CAD tool and see what it changes — a dry run on the server lists the
// footprints it adds, replaces, leaves unchanged and removes — optionally merge (only the
// plan's fixtures are replaced), then import: the server saves the plan as a new version
// based on exactly the version the preview was computed against (a save made in between is
// a 412, and the preview is computed again), and the map document is reloaded.

import { api, ApiError } from '../api.js';
import { $, el } from '../util/dom.js';
import { notify } from '../util/messages.js';

/** Ids listed per kind of change at most; the rest are counted. */
const MAX_LISTED = 200;

const plural = (n, word) => `${n} ${word}${n === 1 ? '' : 's'}`;

export class PlanDialog {
  /** @param {import('../model/map_document.js').MapDocument} mapDocument */
  constructor(mapDocument) {
    this.mapDocument = mapDocument;
    this.dialog = $('plan-dialog');
    this.summary = $('plan-summary');
    /** @type {File | null} */
    this.file = null;
    this.preview = null; // the last dry run's PlanSummary
    this.ticket = 0; // a dry run answered after a newer one started is dropped
    $('plan-button').addEventListener('click', () => this.open());
    $('plan-cancel').addEventListener('click', () => this.dialog.close());
    $('plan-file').addEventListener('change', (e) => this.choose(e.target.files?.[0] ?? null));
    $('plan-merge').addEventListener('change', () => this.dryRun());
    $('plan-import').addEventListener('click', () => this.import());
  }

  open() {
    if (!this.mapDocument.name) return;
    this.file = null;
    this.preview = null;
    $('plan-file').value = '';
    $('plan-merge').checked = false;
    $('plan-import').disabled = true;
    this.#show('idle', 'Choose a plan to see what it changes.');
    this.dialog.showModal();
  }

  async choose(file) {
    this.file = file;
    await this.dryRun();
  }

  /** Ask the server what the chosen plan would change; nothing is written. */
  async dryRun() {
    this.preview = null;
    $('plan-import').disabled = true;
    if (!this.file) return this.#show('idle', 'Choose a plan to see what it changes.');
    const ticket = ++this.ticket;
    this.#show('busy', `Reading ${this.file.name}…`);
    try {
      const summary = await api.importPlan(this.mapDocument.name, this.file, { merge: $('plan-merge').checked, dryRun: true });
      if (ticket !== this.ticket) return;
      this.preview = summary;
      const changes = summary.added.length + summary.replaced.length + summary.removed.length;
      this.#show('ready', ...this.#describe(summary));
      $('plan-import').disabled = changes === 0;
    } catch (e) {
      if (ticket === this.ticket) this.#show('error', this.#problem(e));
    }
  }

  /** Import what the preview showed, then reload the map document. */
  async import() {
    const m = this.mapDocument;
    const preview = this.preview;
    if (!preview || !this.file || !m.confirmDiscard('import the plan')) return;
    $('plan-import').disabled = true;
    this.#show('busy', `Importing ${this.file.name}…`);
    try {
      const s = await api.importPlan(m.name, this.file, { merge: preview.merge, basedOn: preview.based_on });
      this.dialog.close();
      await m.load(m.name, { fit: false });
      notify(
        `Imported ${this.file.name}: ${s.added.length} added, ${s.replaced.length} replaced, ${s.removed.length} removed ` +
          `(${plural(s.footprints_after, 'footprint')}); saved as version ${s.version}.`,
        'ok',
      );
    } catch (e) {
      if (e instanceof ApiError && e.status === 412) {
        notify(`Someone saved “${m.name}” since the preview; here is what the plan changes now.`, 'warn');
        await this.dryRun();
      } else {
        this.#show('error', this.#problem(e));
      }
    }
  }

  /** The preview: what the plan makes, then one line per kind of change with its ids. */
  #describe(s) {
    const scope = s.merge
      ? `merging: the ${plural(s.kept, 'other footprint')} stay`
      : `replacing all ${plural(s.footprints_before, 'footprint')} of the map`;
    const head = el(
      'p',
      {},
      `${this.file.name}: ${plural(s.fixtures, 'fixture')} → ${plural(s.plan_footprints, 'footprint')}, ${scope}. `,
      el('span', { class: 'muted' }, `The map goes from ${s.footprints_before} to ${s.footprints_after} footprints (against version ${s.based_on}).`),
    );
    const kinds = [
      ['added', s.added],
      ['replaced', s.replaced],
      ['unchanged', s.unchanged],
      ['removed', s.removed],
    ];
    const rows = kinds.map(([kind, ids]) => {
      const shown = ids.slice(0, MAX_LISTED).join(', ') + (ids.length > MAX_LISTED ? `, … (${ids.length - MAX_LISTED} more)` : '');
      const title = el('summary', {}, el('b', {}, String(ids.length)), ` ${kind}`);
      return el('details', { 'data-testid': `plan-${kind}`, 'data-count': ids.length, class: `plan-change ${kind}` }, title, ids.length ? el('p', { class: 'ids' }, shown) : null);
    });
    const out = [head, el('div', { class: 'plan-changes' }, rows)];
    if (s.warnings.length)
      out.push(el('details', { 'data-testid': 'plan-warnings', class: 'plan-warnings' }, el('summary', {}, plural(s.warnings.length, 'warning')), el('ul', {}, s.warnings.map((w) => el('li', {}, w)))));
    if (!s.added.length && !s.replaced.length && !s.removed.length) out.push(el('p', {}, 'The map already is this plan: nothing to import.'));
    return out;
  }

  /** A refused plan or request, with the file's own name where the server says plan.csv. */
  #problem(e) {
    const text = e instanceof ApiError ? (e.status === 422 ? e.detail : e.describe()) : e.message;
    return `Cannot import: ${this.file ? text.replace(/^plan\.csv\b/, this.file.name) : text}`;
  }

  #show(state, ...content) {
    this.summary.dataset.state = state;
    this.summary.classList.toggle('muted', state === 'idle' || state === 'busy');
    this.summary.classList.toggle('error', state === 'error');
    this.summary.replaceChildren(...content);
  }
}
