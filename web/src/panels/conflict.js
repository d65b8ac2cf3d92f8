// The save-conflict dialog: someone else saved the map after it was loaded here (412).
// Reload theirs (this tab's unsaved edits are discarded), overwrite knowingly (save again
// based on the server's version), or cancel (nothing saved).

import { $ } from '../util/dom.js';
import { notify } from '../util/messages.js';

/**
 * @param {import('../model/map_document.js').MapDocument} mapDocument
 * @param {import('../api.js').ApiError} err the refused save (its body names the server's version)
 */
export function showConflict(mapDocument, err) {
  const current = err.body?.current_version;
  const { doc } = mapDocument;
  const dialog = $('conflict-dialog');
  $('conflict-text').textContent =
    `Someone else saved “${mapDocument.name}” after you loaded it: you started from version ${doc.version}, ` +
    `the server now has version ${current ?? 'unknown'}. Your changes are not saved yet.`;
  dialog.dataset.currentVersion = current ?? '';
  const close = () => {
    dialog.close();
    for (const b of buttons) b.onclick = null;
  };
  const buttons = [$('conflict-reload'), $('conflict-overwrite'), $('conflict-cancel')];
  $('conflict-reload').onclick = async () => {
    close();
    await mapDocument.load(mapDocument.name, { fit: false });
    notify(`Reloaded ${mapDocument.name} at version ${doc.version}; your unsaved changes were discarded.`, 'warn');
  };
  $('conflict-overwrite').onclick = async () => {
    close();
    if (current) await mapDocument.save(current);
  };
  $('conflict-cancel').onclick = () => {
    close();
    notify('Not saved: the map on the server is newer than yours.', 'warn');
  };
  $('conflict-overwrite').disabled = !current;
  dialog.showModal();
}
