// The map document: the one map open in the editor (its footprints, grid, backdrop as the
// server sent them), loading it, saving it with optimistic concurrency (If-Match) — a
// conflict opens the conflict dialog (reload theirs / overwrite knowingly) — its history,
// the save state in the top bar, and the unsaved-changes guard. Not a tracking session:
// those live on the server (the Track panel).

import { api, ApiError } from '../api.js';
import { $ } from '../util/dom.js';
import { notify } from '../util/messages.js';
import { showConflict } from '../panels/conflict.js';
import { HistoryDialog } from '../panels/history.js';

export class MapDocument extends EventTarget {
  /**
   * @param {import('./footprint_doc.js').FootprintDoc} doc
   * @param {import('./undo.js').UndoStack} undo
   * @param {import('../map/view.js').MapView} view
   * @param {import('../editing/editor.js').Editor} editor
   */
  constructor(doc, undo, view, editor) {
    super();
    this.doc = doc;
    this.undo = undo;
    this.view = view;
    this.editor = editor;
    this.map = null; // the last GET /api/maps/{name} answer
    this.saving = false;
    this.state = $('save-state');

    doc.addEventListener('change', () => this.#renderState());
    undo.addEventListener('change', () => this.#renderState());
    window.addEventListener('beforeunload', (e) => {
      if (this.doc.isDirty()) {
        e.preventDefault();
        e.returnValue = 'You have unsaved changes.';
      }
    });
    $('save-button').addEventListener('click', () => this.save());
    $('reload-button').addEventListener('click', () => this.reload());
    this.history = new HistoryDialog(this);
    $('history-button').addEventListener('click', () => this.showHistory());
    editor.addEventListener('save-request', () => this.save());
  }

  get name() {
    return this.map?.name ?? null;
  }

  /** Ask before throwing unsaved edits away. */
  confirmDiscard(what = 'continue') {
    return !this.doc.isDirty() || confirm(`You have unsaved changes to “${this.name}”. Discard them and ${what}?`);
  }

  async load(name, { fit = true } = {}) {
    const map = await api.getMap(name);
    this.map = map;
    this.editor.select(null);
    this.editor.setTool('select');
    this.doc.load(map.name, map.footprints, map.version);
    if (fit) this.view.setMap(map.name, map.grid, api.occupancyUrl(map.name));
    this.undo.reset();
    for (const w of map.warnings || []) notify(`map ${map.name}: ${w}`, 'warn');
    this.dispatchEvent(new CustomEvent('loaded', { detail: { map } }));
    this.#renderState();
    return map;
  }

  async reload() {
    if (!this.name || !this.confirmDiscard('reload the saved map')) return;
    await this.load(this.name, { fit: false });
    notify(`Reloaded ${this.name} (version ${this.doc.version}).`);
  }

  /** Save; `basedOn` overrides the version sent as If-Match (the knowing overwrite). */
  async save(basedOn = this.doc.version) {
    if (!this.name || this.saving) return false;
    if (!this.doc.isDirty() && basedOn === this.doc.version) {
      notify('Nothing to save: the map is as saved.');
      return false;
    }
    const problems = this.doc.validate();
    if (problems.length) {
      notify(`Cannot save: ${problems.join('; ')}`, 'error');
      return false;
    }
    this.saving = true;
    this.#renderState();
    const snapshot = this.doc.snapshot();
    try {
      const res = await api.saveFootprints(this.name, this.doc.toText(), basedOn);
      // Edits made while the request was in flight stay unsaved.
      this.doc.markSaved(res.version, snapshot);
      this.map = { ...this.map, version: res.version };
      notify(`Saved ${this.name} as version ${res.version}.`, 'ok');
      for (const w of res.warnings || []) notify(`warning: ${w}`, 'warn');
      this.dispatchEvent(new CustomEvent('saved', { detail: { version: res.version } }));
      return true;
    } catch (e) {
      // 412 Precondition Failed: someone saved since our version (409 from older servers).
      if (e instanceof ApiError && (e.status === 412 || e.status === 409)) {
        showConflict(this, e);
      } else {
        notify(`Save failed — ${e instanceof ApiError ? e.describe() : e.message}`, 'error');
      }
      return false;
    } finally {
      this.saving = false;
      this.#renderState();
    }
  }

  showHistory() {
    return this.history.show();
  }

  #renderState() {
    const dirty = this.doc.isDirty();
    const s = this.state;
    s.dataset.dirty = String(dirty);
    s.dataset.version = this.doc.version ?? '';
    s.className = `save-state${dirty ? ' dirty' : ''}`;
    s.textContent = this.saving
      ? 'saving…'
      : `${dirty ? '● unsaved changes' : 'saved'} · v ${this.doc.version ?? '—'}`;
    $('save-button').disabled = this.saving || !this.name || !dirty;
    $('undo').disabled = !this.undo.canUndo();
    $('redo').disabled = !this.undo.canRedo();
    $('loc-stale').hidden = !dirty;
  }
}
