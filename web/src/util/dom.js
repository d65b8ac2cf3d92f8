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

/** Lists of at least this many labels get a search box (a shorter one is read at a glance). */
export const SEARCH_FROM = 20;

/**
 * Show only the `items` (elements with `data-label`) whose label contains the text of the
 * `search` box, ignoring case; the box itself shows only for lists of SEARCH_FROM or more.
 * Returns how many items show.
 */
export function filterByLabel(search, items) {
  search.hidden = items.length < SEARCH_FROM;
  const q = search.hidden ? '' : search.value.trim().toLowerCase();
  let shown = 0;
  for (const item of items) {
    const show = !q || item.dataset.label.toLowerCase().includes(q);
    item.hidden = !show;
    if (show) shown++;
  }
  return shown;
}
