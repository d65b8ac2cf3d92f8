// One map being edited: loading, saving with optimistic concurrency (If-Match), the
// conflict dialog (reload theirs / overwrite knowingly), history, and the unsaved-changes
// guard.

import { api, ApiError } from './api.js';
import { $, el } from './dom.js';
import { notify } from './messages.js';

export class Session extends EventTarget {
  /**
   * @param {import('./doc.js').FootprintDoc} doc
   * @param {import('./undo.js').UndoStack} undo
   * @param {import('./mapview.js').MapView} view
   * @param {import('./editing.js').Editor} editor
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
    $('history-button').addEventListener('click', () => this.showHistory());
    $('history-close').addEventListener('click', () => $('history-dialog').close());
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
        this.#conflict(e);
      } else {
        notify(`Save failed — ${e instanceof ApiError ? e.describe() : e.message}`, 'error');
      }
      return false;
    } finally {
      this.saving = false;
      this.#renderState();
    }
  }

  #conflict(err) {
    const current = err.body?.current_version;
    const dialog = $('conflict-dialog');
    $('conflict-text').textContent =
      `Someone else saved “${this.name}” after you loaded it: you started from version ${this.doc.version}, ` +
      `the server now has version ${current ?? 'unknown'}. Your changes are not saved yet.`;
    dialog.dataset.currentVersion = current ?? '';
    const close = () => {
      dialog.close();
      for (const b of buttons) b.onclick = null;
    };
    const buttons = [$('conflict-reload'), $('conflict-overwrite'), $('conflict-cancel')];
    $('conflict-reload').onclick = async () => {
      close();
      await this.load(this.name, { fit: false });
      notify(`Reloaded ${this.name} at version ${this.doc.version}; your unsaved changes were discarded.`, 'warn');
    };
    $('conflict-overwrite').onclick = async () => {
      close();
      if (current) await this.save(current);
    };
    $('conflict-cancel').onclick = () => {
      close();
      notify('Not saved: the map on the server is newer than yours.', 'warn');
    };
    $('conflict-overwrite').disabled = !current;
    dialog.showModal();
  }

  async showHistory() {
    if (!this.name) return;
    const dialog = $('history-dialog');
    const list = $('history-list');
    list.replaceChildren(el('li', { class: 'muted' }, 'loading…'));
    dialog.showModal();
    try {
      const h = await api.history(this.name);
      const versions = [...(h.versions || [])].reverse();
      if (!versions.length) list.replaceChildren(el('li', { class: 'muted' }, 'No saves yet: the map is as bundled.'));
      else
        list.replaceChildren(
          ...versions.map((v) => {
            const isCurrent = v.version === h.current;
            const restore = el('button', { type: 'button', class: 'small', disabled: isCurrent }, isCurrent ? 'current' : 'Restore');
            restore.addEventListener('click', async () => {
              if (!this.confirmDiscard(`restore version ${v.version}`)) return;
              try {
                await api.restore(this.name, v.version, h.current);
                dialog.close();
                await this.load(this.name, { fit: false });
                notify(`Restored version ${v.version} (saved as ${this.doc.version}).`, 'ok');
              } catch (e) {
                if (e instanceof ApiError && e.status === 412)
                  notify(`Not restored: someone saved “${this.name}” meanwhile (it is now at ${e.body?.current_version ?? 'a newer version'}). Reopen the history and try again.`, 'warn');
                else notify(`Restore failed — ${e instanceof ApiError ? e.describe() : e.message}`, 'error');
              }
            });
            return el(
              'li',
              { 'data-version': v.version },
              el('code', {}, v.version),
              ' ',
              el('span', { class: 'muted' }, new Date(v.saved_at_ms).toLocaleString()),
              ' ',
              restore,
            );
          }),
        );
    } catch (e) {
      list.replaceChildren(el('li', { class: 'error' }, e instanceof ApiError ? e.describe() : e.message));
    }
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
