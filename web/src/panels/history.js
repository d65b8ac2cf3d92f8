// The history dialog: the map's saved versions, newest first; Restore saves an old version
// as the newest (with If-Match, so a save made meanwhile is not overwritten) and reloads.

import { api, ApiError } from '../api.js';
import { $, el } from '../util/dom.js';
import { notify } from '../util/messages.js';

export class HistoryDialog {
  /** @param {import('../model/map_document.js').MapDocument} mapDocument */
  constructor(mapDocument) {
    this.mapDocument = mapDocument;
    this.dialog = $('history-dialog');
    $('history-close').addEventListener('click', () => this.dialog.close());
  }

  async show() {
    const m = this.mapDocument;
    if (!m.name) return;
    const dialog = this.dialog;
    const list = $('history-list');
    list.replaceChildren(el('li', { class: 'muted' }, 'loading…'));
    dialog.showModal();
    try {
      const h = await api.history(m.name);
      const versions = [...(h.versions || [])].reverse();
      if (!versions.length) list.replaceChildren(el('li', { class: 'muted' }, 'No saves yet: the map is as bundled.'));
      else list.replaceChildren(...versions.map((v) => this.#row(v, h.current)));
    } catch (e) {
      list.replaceChildren(el('li', { class: 'error' }, e instanceof ApiError ? e.describe() : e.message));
    }
  }

  /** One saved version, with its Restore button (`current`: the server's newest version). */
  #row(v, current) {
    const m = this.mapDocument;
    const isCurrent = v.version === current;
    const restore = el('button', { type: 'button', class: 'small', disabled: isCurrent }, isCurrent ? 'current' : 'Restore');
    restore.addEventListener('click', async () => {
      if (!m.confirmDiscard(`restore version ${v.version}`)) return;
      try {
        await api.restore(m.name, v.version, current);
        this.dialog.close();
        await m.load(m.name, { fit: false });
        notify(`Restored version ${v.version} (saved as ${m.doc.version}).`, 'ok');
      } catch (e) {
        if (e instanceof ApiError && e.status === 412)
          notify(`Not restored: someone saved “${m.name}” meanwhile (it is now at ${e.body?.current_version ?? 'a newer version'}). Reopen the history and try again.`, 'warn');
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
  }
}
