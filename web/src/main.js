// Entry point: wires the document, map view, editor, panels (labels, footprint, localize,
// track, advisor), the dialogs (floor plan backdrop, store plan import) and the map
// document together.
// The map to open comes from the URL hash (#map=<name>), else the first map on the server.

import 'ol/ol.css';
import './styles/index.css';
import { api, ApiError, askToken } from './api.js';
import { FootprintDoc } from './model/footprint_doc.js';
import { UndoStack } from './model/undo.js';
import { MapView } from './map/view.js';
import { Editor } from './editing/editor.js';
import { LabelPanel } from './panels/labels.js';
import { FootprintPanel } from './panels/footprint.js';
import { LocalizePanel } from './panels/localize/panel.js';
import { AdvisorPanel } from './panels/advisor.js';
import { TrackPanel } from './panels/track.js';
import { MapDocument } from './model/map_document.js';
import { Layout } from './panels/layout.js';
import { BackdropPanel } from './panels/backdrop.js';
import { PlanDialog } from './panels/plan.js';
import { exportPng } from './io/export.js';
import { $, el } from './util/dom.js';
import { notify } from './util/messages.js';

const doc = new FootprintDoc();
const undo = new UndoStack(doc);
const view = new MapView($('map'), doc);
const editor = new Editor(view, doc, undo);
const mapDocument = new MapDocument(doc, undo, view, editor);
const labels = new LabelPanel(doc, view, editor);
const footprintPanel = new FootprintPanel(editor, view, doc);
new LocalizePanel(mapDocument, view, doc);
const track = new TrackPanel(mapDocument, view);
const advisor = new AdvisorPanel(mapDocument, view, doc, editor, undo);

const backdrop = new BackdropPanel(mapDocument, view, editor);
const plan = new PlanDialog(mapDocument);
for (const [button, format] of [
  ['export-button', 'png'],
  ['export-pdf-button', 'pdf'],
]) {
  $(button).addEventListener('click', async () => {
    try {
      const out = await exportPng(view, doc, mapDocument.name, editor, { format });
      window.vlgloc.lastExport = out.layout;
      notify(`Exported ${out.filename} (${out.layout.width} × ${out.layout.height} px) to print.`, 'ok');
    } catch (e) {
      notify(`Export failed — ${e.message}`, 'error');
    }
  });
}

// The panels: one entry each. On a desktop they sit in their `home` column, on tablets
// they become the tabs of one sheet (layout.js).
const layout = new Layout();
const PANELS = [
  { id: 'labels', title: 'Labels', section: 'label-panel', home: 'left-panel' },
  { id: 'footprint', title: 'Footprint', section: 'footprint-panel', home: 'right-panel' },
  { id: 'localize', title: 'Localize', section: 'localize-panel', home: 'right-panel' },
  { id: 'track', title: 'Track', section: 'track-panel', home: 'right-panel' },
  { id: 'advisor', title: 'Advisor', section: 'advisor-panel', home: 'right-panel' },
];
for (const panel of PANELS) layout.add(panel);
layout.move('result-dock', { desktop: 'map-wrap', tablet: 'localize-panel' });
layout.move('advisor-legend', { desktop: 'legend-bar', tablet: 'advisor-panel' });
layout.addEventListener('resize', () => {
  view.map.updateSize();
  syncLegendBar();
});
editor.addEventListener('drawn', () => layout.show('footprint'));
footprintPanel.addEventListener('show', () => layout.show('footprint'));
editor.addEventListener('problem', (e) => notify(e.detail.text, 'warn'));
editor.addEventListener('selection', (e) => {
  if (e.detail.feature && layout.active !== 'footprint' && !layout.collapsed()) layout.show('footprint');
});

// The legend bar below the map: the localization's legend and the localizability legend,
// shown while either is; collapsible, never over the footprints.
const legendParts = [$('map-legend'), $('advisor-legend')];
const shown = (part) => $('legend-bar').contains(part) && !part.hidden;
const syncLegendBar = () => {
  // The bar's own `hidden` must not hide the parts while they are measured.
  const bar = $('legend-bar');
  bar.hidden = false;
  bar.hidden = !legendParts.some(shown);
};
const legendWatch = new MutationObserver(syncLegendBar);
for (const part of legendParts) legendWatch.observe(part, { attributes: true, attributeFilter: ['hidden'] });
window.addEventListener('resize', syncLegendBar);
syncLegendBar();
$('legend-toggle').addEventListener('click', () => {
  const bar = $('legend-bar');
  const collapsed = !bar.classList.contains('collapsed');
  bar.classList.toggle('collapsed', collapsed);
  $('legend-toggle').setAttribute('aria-expanded', String(!collapsed));
  $('legend-toggle').textContent = collapsed ? 'Legend ▸' : 'Legend ▾';
});
// The More menu closes when something in it was used or the user taps elsewhere.
document.addEventListener('click', (e) => {
  const menu = $('more-menu');
  if (menu.open && (!menu.contains(e.target) || e.target.closest('.menu button'))) menu.open = false;
});

// Toolbar.
for (const button of document.querySelectorAll('[data-tool]')) {
  button.addEventListener('click', () => editor.setTool(button.dataset.tool));
}
editor.addEventListener('tool', (e) => {
  for (const b of document.querySelectorAll('[data-tool]')) b.classList.toggle('active', b.dataset.tool === e.detail.tool);
  $('map-hint').textContent = e.detail.hint;
  $('map').dataset.tool = e.detail.tool;
});
editor.setTool('select');
$('undo').addEventListener('click', () => editor.doUndo());
$('redo').addEventListener('click', () => editor.doRedo());
$('snap-toggle').addEventListener('change', (e) => editor.setSnapping(e.target.checked));
labels.addEventListener('renamed', (e) => {
  const { from, to, count, merged } = e.detail;
  notify(`Renamed “${from}” to “${to}” on ${count} footprint${count === 1 ? '' : 's'}${merged ? ` (merged into the existing “${to}”)` : ''}.`, 'ok');
});
view.addEventListener('pointer', (e) => {
  $('map-coords').textContent = `x ${e.detail.x.toFixed(2)} m · y ${e.detail.y.toFixed(2)} m`;
});

// The role of this tab's token: with the label-only token, geometry tools are off.
async function refreshRole() {
  let role;
  try {
    role = (await api.auth()).role;
  } catch {
    role = null;
  }
  const labelOnly = role === 'label';
  document.body.dataset.role = role ?? '';
  $('role-badge').hidden = !labelOnly;
  editor.setLabelOnly(labelOnly);
  for (const b of document.querySelectorAll('[data-tool]')) b.disabled = labelOnly && !['select', 'multi'].includes(b.dataset.tool);
  // The floor plan is what shelves are traced against: the edit token's business.
  $('backdrop-button').disabled = labelOnly;
}
window.addEventListener('vlgloc-token', () => refreshRole());
$('token-button').addEventListener('click', () => askToken());

// Maps.
const select = $('map-select');
let openName = null;

async function open(name) {
  if (name === openName) return;
  if (openName && !mapDocument.confirmDiscard(`open “${name}”`)) {
    select.value = openName;
    return;
  }
  try {
    await mapDocument.load(name);
    openName = name;
    select.value = name;
    if (location.hash !== `#map=${encodeURIComponent(name)}`) history.replaceState(null, '', `#map=${encodeURIComponent(name)}`);
    document.title = `${name} — vlgloc editor`;
    document.body.dataset.ready = 'true';
    document.body.dataset.map = name;
  } catch (e) {
    notify(`Cannot open map “${name}” — ${e instanceof ApiError ? e.describe() : e.message}`, 'error');
    select.value = openName ?? '';
  }
}

function hashMap() {
  const m = /map=([^&]+)/.exec(location.hash);
  return m ? decodeURIComponent(m[1]) : null;
}

async function start() {
  let maps;
  try {
    maps = await api.listMaps();
  } catch (e) {
    notify(`Cannot list maps — ${e instanceof ApiError ? e.describe() : e.message}`, 'error');
    return;
  }
  select.replaceChildren(
    ...maps.map((m) =>
      el('option', { value: m.name, disabled: !!m.error, title: m.error || '' }, m.error ? `${m.name} (cannot load)` : m.name),
    ),
  );
  for (const m of maps) if (m.error) notify(`map ${m.name}: ${m.error}`, 'warn');
  const wanted = hashMap();
  const first = maps.find((m) => m.name === wanted && !m.error) || maps.find((m) => !m.error);
  if (!first) {
    notify('The server has no loadable maps.', 'error');
    return;
  }
  await open(first.name);
}

select.addEventListener('change', () => open(select.value));
window.addEventListener('hashchange', () => {
  const name = hashMap();
  if (name) open(name);
});

// A small, stable hook for the browser tests and the console.
window.vlgloc = {
  doc,
  undo,
  view,
  editor,
  mapDocument,
  layout,
  backdrop,
  plan,
  advisor,
  track,
  pixelOf: (x, y) => view.pixelOf(x, y),
  featureCount: () => doc.source.getFeatures().length,
  geojson: () => doc.toGeoJSON(),
};

refreshRole().then(start);
