// Tiny DOM helpers (no framework).

/**
 * Create an element: el('li', {class: 'x', 'data-testid': 'y'}, 'text', childNode, …).
 * Attribute values of `false`/`null`/`undefined` are skipped; `true` sets an empty attribute.
 */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === false || v === null || v === undefined) continue;
    if (k === 'value' && 'value' in node) node.value = v;
    else node.setAttribute(k, v === true ? '' : String(v));
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

export const $ = (id) => document.getElementById(id);

/** Chips for a list of labels; `classify(label)` returns an extra class per chip. */
export function chips(labels, { testid, classify = () => '', empty = '—' } = {}) {
  const box = el('span', { class: 'chips', 'data-testid': testid });
  if (!labels || !labels.length) box.append(el('span', { class: 'muted' }, empty));
  for (const l of labels || []) box.append(el('span', { class: `chip ${classify(l)}`.trim(), 'data-label': l }, l));
  return box;
}
