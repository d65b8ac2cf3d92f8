// Entry point: wires the document, map view, editor, panels (labels, footprint, localize,
// advisor) and session together.
// The map to open comes from the URL hash (#map=<name>), else the first map on the server.

import 'ol/ol.css';
import './style.css';
import { api, ApiError } from './api.js';
import { FootprintDoc } from './doc.js';
import { UndoStack } from './undo.js';
import { MapView } from './mapview.js';
import { Editor } from './editing.js';
import { LabelPanel } from './labels.js';
import { FootprintPanel } from './footprint.js';
import { LocalizePanel } from './localize.js';
import { AdvisorPanel } from './advisor.js';
import { Session } from './session.js';
import { $, el } from './dom.js';
import { notify } from './messages.js';

const doc = new FootprintDoc();
const undo = new UndoStack(doc);
const view = new MapView($('map'), doc);
const editor = new Editor(view, doc, undo);
const session = new Session(doc, undo, view, editor);
const labels = new LabelPanel(doc, view, editor);
new FootprintPanel(editor, view, doc);
new LocalizePanel(session, view, doc);
const advisor = new AdvisorPanel(session, view, doc, editor, undo);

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

// Maps.
const select = $('map-select');
let openName = null;

async function open(name) {
  if (name === openName) return;
  if (openName && !session.confirmDiscard(`open “${name}”`)) {
    select.value = openName;
    return;
  }
  try {
    await session.load(name);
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
  let maps = [];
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
  session,
  advisor,
  pixelOf: (x, y) => view.pixelOf(x, y),
  featureCount: () => doc.source.getFeatures().length,
  geojson: () => doc.toGeoJSON(),
};

start();
