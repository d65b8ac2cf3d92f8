// The responsive layout. Wide screens (desktop) keep the three columns: labels on the left,
// the other panels on the right. Narrower screens (tablets, phones in landscape) put every
// panel into one sheet with a tab per panel — at the bottom in portrait, at the right in
// landscape — that collapses to its tab bar so the map gets the screen.
//
// A panel is one entry: `layout.add({ id, title, section, home })`, where `section` is the
// id of its <section> and `home` the desktop column it lives in (`left-panel` or
// `right-panel`). Nothing else needs to know about it.

import { $, el } from '../util/dom.js';

/** Below this width the panels become a tabbed sheet. */
export const TABLET_QUERY = '(max-width: 1279px)';

export class Layout extends EventTarget {
  constructor() {
    super();
    /** @type {{id: string, title: string, section: HTMLElement, home: HTMLElement, tab: HTMLButtonElement}[]} */
    this.panels = [];
    /** Elements that live elsewhere on a tablet: {node, desktop, tablet} parents. */
    this.moves = [];
    this.active = null;
    this.sheet = $('sheet');
    this.body = $('sheet-body');
    this.tabs = $('sheet-tabs');
    this.toggle = $('sheet-toggle');
    this.query = window.matchMedia(TABLET_QUERY);
    this.query.addEventListener('change', () => this.#place());
    this.toggle.addEventListener('click', () => this.setCollapsed(!this.collapsed()));
    // Touch screens get finger-sized controls whatever their width.
    const touch = navigator.maxTouchPoints > 0 || window.matchMedia('(pointer: coarse)').matches;
    document.body.classList.toggle('touch', touch);
    // The map must be told when its box changes size (sheet collapsed, orientation).
    this.resize = new ResizeObserver(() => this.dispatchEvent(new Event('resize')));
    this.resize.observe($('map-area'));
  }

  /** Register a panel (one entry per panel; see the module comment). */
  add({ id, title, section, home = 'right-panel' }) {
    const tab = el(
      'button',
      { type: 'button', role: 'tab', class: 'sheet-tab', 'data-testid': `sheet-tab-${id}`, 'data-panel': id, 'aria-selected': 'false' },
      title,
    );
    tab.addEventListener('click', () => this.show(id));
    this.tabs.append(tab);
    const entry = { id, title, section: $(section), home: $(home), tab };
    entry.section.dataset.panel = id;
    this.panels.push(entry);
    if (!this.active) this.active = id;
    this.#place();
    return entry;
  }

  /**
   * Put an element into `tablet` (an element id) on tablets and back at the end of
   * `desktop` otherwise (e.g. the per-camera cards: under the map on a desktop, inside the
   * localize panel on a tablet, so the map keeps its room).
   */
  move(id, { desktop, tablet }) {
    this.moves.push({ node: $(id), desktop: $(desktop), tablet: $(tablet) });
    this.#place();
  }

  isTablet() {
    return this.query.matches;
  }

  collapsed() {
    return this.sheet.classList.contains('collapsed');
  }

  setCollapsed(collapsed) {
    this.sheet.classList.toggle('collapsed', collapsed);
    this.toggle.setAttribute('aria-expanded', String(!collapsed));
    this.toggle.textContent = collapsed ? '▴' : '▾';
    this.toggle.title = collapsed ? 'Show the panel' : 'Hide the panel (more room for the map)';
    document.body.dataset.sheet = collapsed ? 'collapsed' : 'open';
  }

  /** Bring a panel to the front (on a tablet: its tab, sheet opened). */
  show(id) {
    if (!this.panels.some((p) => p.id === id)) return;
    this.active = id;
    if (this.isTablet()) this.setCollapsed(false);
    this.#renderTabs();
    const p = this.panels.find((q) => q.id === id);
    if (!this.isTablet()) p.section.scrollIntoView({ block: 'nearest' });
  }

  #renderTabs() {
    for (const p of this.panels) {
      const on = p.id === this.active;
      p.tab.setAttribute('aria-selected', String(on));
      p.tab.classList.toggle('active', on);
      p.section.classList.toggle('sheet-hidden', this.isTablet() && !on);
    }
  }

  #place() {
    const tablet = this.isTablet();
    document.body.dataset.layout = tablet ? 'tablet' : 'desktop';
    this.sheet.hidden = !tablet;
    for (const p of this.panels) {
      const parent = tablet ? this.body : p.home;
      if (p.section.parentElement !== parent) parent.append(p.section);
    }
    for (const m of this.moves) {
      const parent = tablet ? m.tablet : m.desktop;
      if (m.node.parentElement !== parent) parent.append(m.node);
    }
    if (!document.body.dataset.sheet) this.setCollapsed(false);
    this.#renderTabs();
    this.dispatchEvent(new Event('resize'));
  }
}
