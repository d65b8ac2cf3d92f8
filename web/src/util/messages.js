// Notifications in the corner: info/ok fade away, warnings and errors stay until closed.

import { el } from './dom.js';

/** @param {'info'|'ok'|'warn'|'error'} kind */
export function notify(text, kind = 'info') {
  const box = document.getElementById('messages');
  const close = el('button', { type: 'button', class: 'icon', title: 'Dismiss', 'aria-label': 'Dismiss' }, '×');
  const msg = el('div', { class: `message ${kind}`, 'data-testid': 'message', 'data-kind': kind, role: kind === 'error' ? 'alert' : 'status' }, el('span', {}, text), close);
  close.addEventListener('click', () => msg.remove());
  box.append(msg);
  while (box.children.length > 6) box.firstElementChild.remove();
  if (kind === 'info' || kind === 'ok') setTimeout(() => msg.remove(), 6000);
  return msg;
}
