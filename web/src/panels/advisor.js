// The map advisor in the editor: the Localizability layer (expected error of VLG-Loc's
// vision-only estimate per position, with its legend) and the coverage figure in the toolbar,
// recomputed on the server after every edit before anything is saved (what-if: the
// unsaved document is sent), and the Advisor panel: suggested label edits with their
// predicted effect; clicking one highlights its footprints, Apply performs it as one
// undoable edit (relabels, or a label dropped from recognition).

import { api, ApiError } from '../api.js';
import { $, el } from '../util/dom.js';
import { notify } from '../util/messages.js';

const pct = (x) => `${Math.round(100 * x)}%`;
const RECOMPUTE_DELAY_MS = 350;

export class AdvisorPanel extends EventTarget {
  /**
   * @param {import('../model/map_document.js').MapDocument} mapDocument
   * @param {import('../map/view.js').MapView} view
   * @param {import('../model/footprint_doc.js').FootprintDoc} doc
   * @param {import('../editing/editor.js').Editor} editor
   * @param {import('../model/undo.js').UndoStack} undo
   */
  constructor(mapDocument, view, doc, editor, undo) {
    super();
    this.mapDocument = mapDocument;
    this.view = view;
    this.doc = doc;
    this.editor = editor;
    this.undo = undo;
    /** The last assessment shown (the server's advise answer), and its request number. */
    this.current = null;
    this.suggestions = [];
    /** Which document state the suggestions were computed for. */
    this.suggestedFor = null;
    this.selected = null;
    this.seq = 0;
    this.timer = null;
    /** Aborts the advice in flight (a newer edit supersedes it; the server stops it). */
    this.inFlight = null;

    mapDocument.addEventListener('loaded', () => {
      this.current = null;
      this.suggestions = [];
      this.suggestedFor = null;
      this.#select(null);
      this.#renderList();
      this.schedule(0);
    });
    doc.addEventListener('change', (e) => {
      if (e.detail.kind !== 'load' && e.detail.kind !== 'saved') this.schedule();
    });
    $('layer-localizability').addEventListener('change', () => this.#showLayer());
    $('advisor-suggest').addEventListener('click', () => this.suggest());
    $('advisor-model').addEventListener('change', () => {
      this.suggestions = [];
      this.suggestedFor = null;
      this.#renderList();
      this.schedule(0);
    });
  }

  /** The request body: the unsaved document, its exclusions, the chosen model. */
  #body(suggestions) {
    const body = { footprints: this.doc.toGeoJSON(), suggestions };
    if (this.doc.excluded.length) body.exclude_labels = [...this.doc.excluded];
    if ($('advisor-model').value === 'log') body.confusion = 'log';
    return body;
  }

  /** Recompute the layer and the coverage after `delay` ms (edits in a burst coalesce). */
  schedule(delay = RECOMPUTE_DELAY_MS) {
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.assess(), delay);
  }

  /**
   * The advice with its progress: the status says how far it is and the layer is painted
   * band by band as the server computes it; a newer request aborts this one.
   */
  async #advise(suggestions, seq, status) {
    this.inFlight?.abort();
    const controller = new AbortController();
    this.inFlight = controller;
    try {
      return await api.adviseStreaming(
        this.mapDocument.name,
        this.#body(suggestions),
        (p) => {
          if (seq !== this.seq) return;
          status.dataset.progress = `${p.stage} ${p.done ?? 0}/${p.of ?? 1}`;
          if (p.stage === 'signatures') status.textContent = 'what every pose sees…';
          if (p.stage === 'layer') {
            status.textContent = `localizability ${Math.round((100 * p.done) / p.of)}%…`;
            if ($('layer-localizability').checked) this.view.setLocalizability(p.layer);
          }
          if (p.stage === 'suggestions') status.textContent = `evaluating candidate edit ${p.done + 1} of ${p.of}…`;
        },
        controller.signal,
      );
    } finally {
      if (this.inFlight === controller) this.inFlight = null;
    }
  }

  async assess() {
    if (!this.mapDocument.name) return;
    const seq = ++this.seq;
    const status = $('advisor-status');
    status.textContent = 'recomputing…';
    status.dataset.state = 'busy';
    try {
      const answer = await this.#advise(0, seq, status);
      if (seq !== this.seq) return; // a newer edit has been sent meanwhile
      this.current = answer;
      this.#render();
      status.textContent = `${answer.model} · ${answer.what_if && this.doc.isDirty() ? 'unsaved edits included' : 'as saved'}`;
      status.dataset.state = 'ok';
      this.dispatchEvent(new CustomEvent('assessed', { detail: answer }));
    } catch (e) {
      if (seq !== this.seq || e.name === 'AbortError') return;
      if (e instanceof ApiError && e.status === 503) {
        status.textContent = 'server busy; retrying…';
        this.schedule(1500);
        return;
      }
      status.textContent = `cannot assess — ${e instanceof ApiError ? e.describe() : e.message}`;
      status.dataset.state = 'error';
    }
  }

  async suggest() {
    if (!this.mapDocument.name) return;
    const button = $('advisor-suggest');
    button.disabled = true;
    const status = $('advisor-status');
    status.textContent = 'evaluating candidate edits…';
    status.dataset.state = 'busy';
    const seq = ++this.seq;
    const state = this.doc.undoState();
    try {
      const answer = await this.#advise(10, seq, status);
      if (seq === this.seq) {
        this.current = answer;
        this.#render();
      }
      this.suggestions = answer.suggestions || [];
      this.suggestedFor = state;
      this.#select(null);
      this.#renderList();
      status.textContent = `${this.suggestions.length} suggestion${this.suggestions.length === 1 ? '' : 's'} from ${answer.stats.candidates} candidates · ${answer.model}`;
      status.dataset.state = 'ok';
    } catch (e) {
      if (e.name === 'AbortError') return;
      status.textContent = `cannot suggest — ${e instanceof ApiError ? e.describe() : e.message}`;
      status.dataset.state = 'error';
    } finally {
      button.disabled = false;
    }
  }

  #render() {
    const a = this.current;
    const cov = $('coverage');
    cov.replaceChildren(el('span', { class: 'coverage-word' }, 'coverage '), pct(a.coverage));
    cov.dataset.coverage = String(a.coverage);
    cov.title = `Share of poses where VLG-Loc's vision-only estimate is expected within ${a.covered_m} m (${a.model}); mean expected error ${a.mean_expected_error_m.toFixed(2)} m`;
    this.#showLayer();
    const legend = $('advisor-legend');
    const stops = a.legend || [];
    legend.title = `Localizability: VLG-Loc's expected error per position · coverage ${pct(a.coverage)} within ${a.covered_m} m · mean ${a.mean_expected_error_m.toFixed(2)} m`;
    legend.replaceChildren(
      el('div', { class: 'legend-title' }, 'Localizability: expected error'),
      el(
        'div',
        { class: 'advisor-scale' },
        el('div', { class: 'advisor-ramp', style: `background: linear-gradient(90deg, ${stops.map((s) => s.color).join(', ')})` }),
        el(
          'div',
          { class: 'advisor-ticks' },
          ...stops.map((s, i) => el('span', { 'data-testid': 'advisor-legend-stop', 'data-error': s.error_m }, `${i === stops.length - 1 ? '≥ ' : ''}${s.error_m} m`)),
        ),
      ),
    );
    this.#renderList();
  }

  #showLayer() {
    // The legend's place is kept from the start (it reads "computing…" until the first
    // assessment), so the map does not change size under a finger when the answer arrives.
    const checked = $('layer-localizability').checked;
    this.view.setLocalizability(checked && this.current ? this.current.layer : null);
    $('advisor-legend').hidden = !checked;
  }

  #stale() {
    return this.suggestedFor !== null && this.suggestedFor !== this.doc.undoState();
  }

  #renderList() {
    const list = $('advisor-list');
    $('advisor-stale').hidden = !this.#stale() || !this.suggestions.length;
    if (!this.suggestions.length) {
      list.replaceChildren(
        el('li', { class: 'muted empty' }, this.suggestedFor ? 'No edit among the candidates helps.' : 'Press “Suggest edits” to evaluate candidate label edits.'),
      );
      return;
    }
    const before = this.current;
    list.replaceChildren(
      ...this.suggestions.map((s) => {
        const apply = el('button', { type: 'button', class: 'small primary', 'data-testid': 'advisor-apply', disabled: this.#stale() }, 'Apply');
        apply.addEventListener('click', (e) => {
          e.stopPropagation();
          this.apply(s);
        });
        const li = el(
          'li',
          {
            class: `suggestion${this.selected === s ? ' active' : ''}`,
            'data-testid': 'advisor-suggestion',
            'data-kind': s.kind,
            'data-rank': s.rank,
            'data-footprints': s.footprints.join(' '),
          },
          el('div', { class: 'suggestion-head' }, el('b', {}, `${s.rank}. ${s.kind.replace('_', ' ')}`), ' ', el('span', { class: 'muted' }, s.labels.join(' / ')), s.speculative ? el('span', { class: 'tag' }, 'speculative') : null),
          el(
            'div',
            { class: 'suggestion-effect', 'data-testid': 'advisor-effect' },
            `coverage ${before ? pct(before.coverage) : '—'} → ${pct(s.coverage_after)} · error ${before ? before.mean_expected_error_m.toFixed(2) : '—'} → ${s.mean_expected_error_m_after.toFixed(2)} m`,
          ),
          el('div', { class: 'suggestion-text' }, s.sentence),
          el('div', { class: 'row buttons' }, apply),
        );
        li.addEventListener('click', () => this.#select(this.selected === s ? null : s));
        return li;
      }),
    );
  }

  #select(s) {
    this.selected = s;
    this.view.setAdvisorHighlight(s ? s.footprints : []);
    if (s) {
      const feats = s.footprints.map((id) => this.doc.byId(id)).filter(Boolean);
      if (feats.length) this.view.fitFeatures(feats);
    }
    this.#renderList();
  }

  /** Perform a suggestion as one undoable edit. */
  apply(s) {
    const missing = s.relabel.filter((r) => !this.doc.byId(r.footprint));
    if (missing.length) {
      notify(`Cannot apply: footprint ${missing.map((r) => r.footprint).join(', ')} is gone.`, 'error');
      return false;
    }
    for (const r of s.relabel) this.doc.setLabel([this.doc.byId(r.footprint)], r.label);
    if (s.exclude_labels.length) this.doc.setExcluded([...this.doc.excluded, ...s.exclude_labels]);
    this.undo.commit();
    this.editor.reselect();
    notify(`Applied: ${s.sentence.split('. Predicted')[0]}. Undo with Ctrl+Z; save to keep it.`, 'ok');
    this.suggestions = [];
    this.suggestedFor = null;
    this.#select(null);
    return true;
  }
}
