// Editor tests in headless Chromium against a real `vlgloc serve` on a copy of the demo
// store. Assertions read the saved GeoJSON back from disk and the API, not only the DOM.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startEnv, drawRectangle, clickMap, mapPixel, bbox } from './harness.js';

let env;
before(async () => {
  env = await startEnv();
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 120_000 };

/** A free spot of the demo store: the aisle between the gondolas' east ends and the fridges. */
const RECT = [
  [8.4, 4.4],
  [8.9, 4.7],
];

async function saveAndWait(page) {
  await page.getByTestId('save-button').click();
  await page.waitForFunction(() => document.getElementById('save-state').dataset.dirty === 'false' && !document.getElementById('save-state').textContent.includes('saving'));
  return page.getByTestId('save-state').getAttribute('data-version');
}

const near = (a, b, tol = 0.06) => Math.abs(a - b) <= tol;

test('draw a rectangle, label it, save, reload and find it', T, async () => {
  const map = env.freshMap('draw', (fc) => {
    // Unknown members the editor must keep when it saves.
    fc.features[0].properties.note = 'keep me';
    fc.features[0].properties.height_m = 1.8;
    fc.features[0]['x-survey'] = { by: 'staff', year: 2024 };
  });
  const before = env.readFootprints(map);
  const page = await env.openEditor(map);
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'false');

  await drawRectangle(page, ...RECT);
  await page.waitForFunction(() => window.vlgloc.featureCount() === 14);
  const id = await page.getByTestId('footprint-id').textContent();
  assert.match(id, /^fp-[0-9a-z]{8}$/, 'a new footprint gets a stable fp-<random> id');
  // The label field is focused for the new footprint: type a new label.
  await page.getByTestId('footprint-label').fill('test shelf');
  await page.getByTestId('footprint-label').press('Enter');
  await page.waitForSelector('[data-testid=label-row][data-label="test shelf"]');
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'true');
  await env.screenshot(page, 'editor-drawn-rectangle');

  const version = await saveAndWait(page);

  // On disk: the new feature, exactly the rectangle drawn, with its id and label.
  const saved = env.readFootprints(map);
  assert.equal(saved.features.length, 14);
  assert.equal(saved.name, before.name, 'top-level members are preserved');
  const mine = saved.features.find((f) => f.properties.id === id);
  assert.ok(mine, `saved file has the new footprint ${id}`);
  assert.equal(mine.properties.label, 'test shelf');
  assert.equal(mine.geometry.type, 'Polygon');
  const [x0, y0, x1, y1] = bbox(mine);
  assert.ok(near(x0, 8.4) && near(y0, 4.4) && near(x1, 8.9) && near(y1, 4.7), `rectangle bbox ${[x0, y0, x1, y1]}`);
  assert.equal(mine.geometry.coordinates[0].length, 5, 'a closed rectangle ring');
  // Untouched features and their unknown properties / foreign members survive.
  assert.deepEqual(saved.features[0].properties, { id: 'gondola-1-south', label: 'gum', note: 'keep me', height_m: 1.8 });
  assert.deepEqual(saved.features[0]['x-survey'], { by: 'staff', year: 2024 });
  for (const f of before.features)
    assert.deepEqual(
      saved.features.find((g) => g.properties.id === f.properties.id).geometry.coordinates,
      f.geometry.coordinates,
      `geometry of ${f.properties.id} unchanged`,
    );

  // Through the API: the same version and content.
  const api = await env.api('GET', `/api/maps/${map}`);
  assert.equal(api.status, 200);
  assert.equal(api.data.version, version);
  assert.equal(api.headers.get('etag'), `"${version}"`);
  assert.ok(api.data.footprints.features.some((f) => f.properties.id === id && f.properties.label === 'test shelf'));
  assert.ok(api.data.labels.some((l) => l.label === 'test shelf' && l.count === 1));

  // Reload the page: the editor shows it, and clicking it selects the same id.
  await page.reload();
  await page.waitForFunction((m) => document.body.dataset.map === m && window.vlgloc.featureCount() === 14, map);
  await page.waitForSelector('[data-testid=label-row][data-label="test shelf"]');
  await clickMap(page, 8.65, 4.55);
  await page.waitForFunction((id) => document.getElementById('footprint-id').textContent === id, id);
  assert.equal(await page.getByTestId('footprint-label').inputValue(), 'test shelf');
  await env.screenshot(page, 'editor-reloaded-selected');
  await page.close();
});

test('undo and redo (keyboard and buttons), Esc cancels a drawing', T, async () => {
  const map = env.freshMap('undo');
  const page = await env.openEditor(map);
  const count = () => page.evaluate(() => window.vlgloc.featureCount());
  const label = (id) => page.evaluate((id) => window.vlgloc.doc.byId(id)?.get('props').label ?? null, id);

  // Esc while drawing: nothing is added.
  await page.getByTestId('tool-rectangle').click();
  await clickMap(page, ...RECT[0]);
  const [px, py] = await mapPixel(page, ...RECT[1]);
  await page.mouse.move(px, py, { steps: 5 });
  await page.keyboard.press('Escape');
  await page.mouse.click(px + 40, py + 40);
  await page.waitForTimeout(200);
  assert.equal(await count(), 13, 'Esc cancelled the rectangle in progress');
  await page.keyboard.press('Escape'); // leave the drawing tool

  await drawRectangle(page, ...RECT);
  await page.waitForFunction(() => window.vlgloc.featureCount() === 14);
  const id = await page.getByTestId('footprint-id').textContent();
  await page.getByTestId('footprint-label').fill('undo me');
  await page.getByTestId('footprint-label').press('Enter');
  assert.equal(await label(id), 'undo me');
  await page.locator('#map').focus();

  await page.keyboard.press('Control+z');
  assert.equal(await label(id), 'unlabeled', 'first undo reverts the relabel');
  await page.keyboard.press('Control+z');
  assert.equal(await count(), 13, 'second undo removes the rectangle');
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'false', 'back at the saved state');
  await page.keyboard.press('Control+Shift+z');
  assert.equal(await count(), 14, 'redo brings the rectangle back');
  assert.equal(await label(id), 'unlabeled');
  await page.keyboard.press('Control+Shift+Z');
  assert.equal(await label(id), 'undo me', 'redo reapplies the label');
  assert.ok(await page.getByTestId('redo').isDisabled());

  // The toolbar buttons do the same.
  await page.getByTestId('undo').click();
  assert.equal(await label(id), 'unlabeled');
  await page.getByTestId('redo').click();
  assert.equal(await label(id), 'undo me');

  // Deleting a footprint is undoable too.
  await clickMap(page, 5.4, 1.7); // gondola-1-south (gum)
  await page.waitForFunction(() => document.getElementById('footprint-id').textContent === 'gondola-1-south');
  await page.getByTestId('footprint-delete').click();
  assert.equal(await count(), 13);
  await page.locator('#map').focus();
  await page.keyboard.press('Control+z');
  assert.equal(await count(), 14);
  assert.equal(await label('gondola-1-south'), 'gum');

  // What is saved is what the editor shows after undo/redo.
  await saveAndWait(page);
  const saved = env.readFootprints(map);
  assert.equal(saved.features.length, 14);
  assert.equal(saved.features.find((f) => f.properties.id === id)?.properties.label, 'undo me');
  assert.equal(saved.features[0].properties.id, 'gondola-1-south', 'an undone delete keeps the feature in place');
  await page.close();
});

test('vertex editing: move, insert and delete vertices, drag and delete footprints, snapping', T, async () => {
  const map = env.freshMap('vertex');
  const page = await env.openEditor(map);
  const ring = (id) => page.evaluate((id) => window.vlgloc.doc.byId(id).getGeometry().getCoordinates()[0], id);
  const drag = async (from, to) => {
    const [ax, ay] = await mapPixel(page, ...from);
    const [bx, by] = await mapPixel(page, ...to);
    await page.mouse.move(ax, ay, { steps: 3 });
    await page.mouse.down();
    await page.mouse.move(bx, by, { steps: 10 });
    await page.mouse.up();
  };

  await drawRectangle(page, ...RECT);
  await page.waitForFunction(() => window.vlgloc.featureCount() === 14);
  const id = await page.getByTestId('footprint-id').textContent();
  await page.getByTestId('footprint-label').fill('vertex test');
  await page.getByTestId('footprint-label').press('Enter');
  await page.locator('#map').focus();
  const start = await ring(id);

  // Move the (8.9, 4.7) corner to (9.0, 4.8).
  await drag([8.9, 4.7], [9.0, 4.8]);
  let r = await ring(id);
  assert.ok(r.some(([x, y]) => near(x, 9.0, 0.03) && near(y, 4.8, 0.03)), `moved vertex in ${JSON.stringify(r)}`);
  assert.equal(r.length, start.length, 'moving keeps the vertex count');

  // Insert a vertex by dragging the middle of the bottom edge (y = 4.4) down.
  await drag([8.65, 4.4], [8.65, 4.25]);
  r = await ring(id);
  assert.equal(r.length, start.length + 1, 'dragging an edge inserts a vertex');
  assert.ok(r.some(([x, y]) => near(x, 8.65, 0.03) && near(y, 4.25, 0.03)));

  // Delete it again with Alt+click.
  const [vx, vy] = await mapPixel(page, 8.65, 4.25);
  await page.mouse.move(vx, vy, { steps: 3 });
  await page.keyboard.down('Alt');
  await page.mouse.click(vx, vy);
  await page.keyboard.up('Alt');
  await page.waitForFunction(([id, n]) => window.vlgloc.doc.byId(id).getGeometry().getCoordinates()[0].length === n, [id, start.length]);

  // Drag the whole footprint by its inside: every vertex moves by the same offset.
  const before = await ring(id);
  await drag([8.6, 4.55], [8.5, 4.45]);
  const after = await ring(id);
  const dx = after[0][0] - before[0][0];
  const dy = after[0][1] - before[0][1];
  assert.ok(near(dx, -0.1, 0.03) && near(dy, -0.1, 0.03), `translated by ${dx}, ${dy}`);
  after.forEach(([x, y], k) => assert.ok(near(x - before[k][0], dx, 1e-6) && near(y - before[k][1], dy, 1e-6)));

  // Snapping: a new rectangle whose corner is placed 3 px from a gondola corner lands on it.
  const [cx, cy] = await mapPixel(page, 8.0, 5.7); // gondola-3-north's north-east corner
  await page.getByTestId('tool-rectangle').click();
  await page.mouse.move(cx + 3, cy - 3, { steps: 4 });
  await page.mouse.click(cx + 3, cy - 3);
  const [ex, ey] = await mapPixel(page, 8.5, 6.2);
  await page.mouse.move(ex, ey, { steps: 6 });
  await page.mouse.click(ex, ey);
  await page.waitForFunction(() => window.vlgloc.featureCount() === 15);
  const snappedId = await page.getByTestId('footprint-id').textContent();
  const snapped = await ring(snappedId);
  assert.ok(snapped.some(([x, y]) => Math.abs(x - 8.0) < 1e-9 && Math.abs(y - 5.7) < 1e-9), `snapped corner in ${JSON.stringify(snapped)}`);
  await env.screenshot(page, 'editor-vertex-editing');

  // Delete it with the Delete key.
  await page.locator('#map').focus();
  await page.keyboard.press('Delete');
  assert.equal(await page.evaluate(() => window.vlgloc.featureCount()), 14);

  await saveAndWait(page);
  const saved = env.readFootprints(map).features.find((f) => f.properties.id === id);
  assert.deepEqual(saved.geometry.coordinates[0].slice(0, -1).map(([x, y]) => [x.toFixed(4), y.toFixed(4)]), after.slice(0, -1).map(([x, y]) => [x.toFixed(4), y.toFixed(4)]));
  await page.close();
});

test('draw a polygon: Backspace removes the last vertex, clicking the first vertex closes it', T, async () => {
  const map = env.freshMap('polygon');
  const page = await env.openEditor(map);
  await page.getByTestId('tool-polygon').click();
  for (const p of [[0.2, 4.5], [0.8, 4.5], [0.8, 5.6], [0.5, 6.2]]) await clickMap(page, ...p);
  await page.keyboard.press('Backspace'); // drop (0.5, 6.2)
  await clickMap(page, 0.2, 5.6);
  await clickMap(page, 0.2, 4.5); // the first vertex: finishes the polygon
  await page.waitForFunction(() => window.vlgloc.featureCount() === 14);
  await page.getByTestId('footprint-label').fill('magazines');
  await page.getByTestId('footprint-label').press('Enter');
  await saveAndWait(page);
  const f = env.readFootprints(map).features.find((g) => g.properties.label === 'magazines');
  assert.ok(f, 'saved');
  const ring = f.geometry.coordinates[0];
  assert.equal(ring.length, 5, `four vertices and the closing one: ${JSON.stringify(ring)}`);
  assert.deepEqual(ring[0], ring[4]);
  const [x0, y0, x1, y1] = bbox(f);
  assert.ok(near(x0, 0.2) && near(y0, 4.5) && near(x1, 0.8) && near(y1, 5.6), `bbox ${[x0, y0, x1, y1]}`);
  await page.close();
});

test('rename a label everywhere, search and highlight in the label panel', T, async () => {
  const map = env.freshMap('rename');
  const page = await env.openEditor(map);
  const snackRow = page.locator('[data-testid=label-row][data-label="snack"]');
  assert.equal(await snackRow.getByTestId('label-count').textContent(), '2');

  // Search filters the list.
  await page.getByTestId('label-search').fill('sna');
  assert.equal(await page.locator('[data-testid=label-row]').count(), 1);
  await page.getByTestId('label-search').fill('');
  assert.equal(await page.locator('[data-testid=label-row]').count(), 11);

  // Click highlights.
  await snackRow.click();
  await page.waitForSelector('[data-testid=label-row][data-label="snack"].active');
  assert.equal(await page.evaluate(() => window.vlgloc.view.highlightLabel), 'snack');

  await page.locator('[data-testid=label-row][data-label="snack"]').getByTestId('label-rename').click();
  await page.getByTestId('label-rename-input').fill('salty snack');
  await page.getByTestId('label-rename-input').press('Enter');
  await page.waitForSelector('[data-testid=label-row][data-label="salty snack"]');
  assert.equal(await page.locator('[data-testid=label-row][data-label="snack"]').count(), 0);
  assert.equal(await page.locator('[data-testid=label-row][data-label="salty snack"]').getByTestId('label-count').textContent(), '2');
  await env.screenshot(page, 'editor-renamed-label');

  await saveAndWait(page);
  const saved = env.readFootprints(map);
  const labelOf = (id) => saved.features.find((f) => f.properties.id === id).properties.label;
  assert.equal(labelOf('gondola-2-south'), 'salty snack');
  assert.equal(labelOf('gondola-3-south'), 'salty snack');
  assert.ok(!saved.features.some((f) => f.properties.label === 'snack'));
  const api = await env.api('GET', `/api/maps/${map}`);
  assert.deepEqual(api.data.labels.find((l) => l.label === 'salty snack'), { label: 'salty snack', count: 2 });

  // Unsaved changes make leaving the page ask first.
  await page.locator('[data-testid=label-row][data-label="bread"]').getByTestId('label-rename').click();
  await page.getByTestId('label-rename-input').fill('bakery');
  await page.getByTestId('label-rename-input').press('Enter');
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'true');
  const asked = new Promise((resolve) =>
    page.once('dialog', async (d) => {
      resolve(d.type());
      await d.dismiss();
    }),
  );
  await page.close({ runBeforeUnload: true });
  assert.equal(await asked, 'beforeunload');
  if (!page.isClosed()) await page.close();
});

test('a save made behind the editor\u2019s back is a 412 conflict: overwrite knowingly, or reload theirs', T, async () => {
  const map = env.freshMap('conflict');
  const page = await env.openEditor(map);
  const loaded = await page.getByTestId('save-state').getAttribute('data-version');

  // The editor renames entrance → main entrance (unsaved).
  await page.locator('[data-testid=label-row][data-label="entrance"]').getByTestId('label-rename').click();
  await page.getByTestId('label-rename-input').fill('main entrance');
  await page.getByTestId('label-rename-input').press('Enter');

  // Someone else saves first, through the API with the current version.
  const theirs = (await env.api('GET', `/api/maps/${map}`)).data;
  assert.equal(theirs.version, loaded);
  theirs.footprints.features.find((f) => f.properties.id === 'gondola-3-north').properties.label = 'bakery';
  const put = await env.api('PUT', `/api/maps/${map}/footprints`, { body: JSON.stringify(theirs.footprints), headers: { 'If-Match': `"${loaded}"`, 'Content-Type': 'application/geo+json' } });
  assert.equal(put.status, 200, put.text);
  const theirVersion = put.data.version;

  const stale = page.waitForResponse((r) => r.request().method() === 'PUT');
  await page.getByTestId('save-button').click();
  const staleResponse = await stale;
  assert.equal(staleResponse.status(), 412, 'a stale If-Match is 412 Precondition Failed');
  assert.equal(staleResponse.headers()['content-type'], 'application/problem+json');
  const dialog = page.getByTestId('conflict-dialog');
  await dialog.waitFor({ state: 'visible' });
  const text = await page.getByTestId('conflict-text').textContent();
  assert.match(text, /Someone else saved/);
  assert.ok(text.includes(theirVersion) && text.includes(loaded), text);
  await env.screenshot(page, 'editor-conflict-dialog');
  assert.equal(env.readFootprints(map).features.find((f) => f.properties.id === 'gondola-3-north').properties.label, 'bakery', 'nothing overwritten yet');

  // Overwrite = save again with their version as If-Match.
  const overwrite = page.waitForRequest((r) => r.method() === 'PUT');
  await page.getByTestId('conflict-overwrite').click();
  assert.equal((await overwrite).headers()['if-match'], `"${theirVersion}"`);
  const mine = await page.waitForFunction((v) => {
    const s = document.getElementById('save-state');
    return s.dataset.dirty === 'false' && s.dataset.version !== v && s.dataset.version;
  }, loaded);
  const myVersion = await mine.jsonValue();
  let saved = env.readFootprints(map);
  assert.equal(saved.features.find((f) => f.properties.id === 'entrance').properties.label, 'main entrance');
  assert.equal(saved.features.find((f) => f.properties.id === 'gondola-3-north').properties.label, 'bread', 'the editor’s state replaced theirs');
  const history = (await env.api('GET', `/api/maps/${map}/history`)).data;
  assert.equal(history.current, myVersion);
  assert.ok(history.versions.some((v) => v.version === theirVersion), 'their version stays in the history');

  // Second round: another edit in the editor, another save behind its back; reload theirs.
  await page.locator('[data-testid=label-row][data-label="drink"]').getByTestId('label-rename').click();
  await page.getByTestId('label-rename-input').fill('beverages');
  await page.getByTestId('label-rename-input').press('Enter');
  const again = (await env.api('GET', `/api/maps/${map}`)).data;
  again.footprints.features.find((f) => f.properties.id === 'register').properties.label = 'checkout';
  const put2 = await env.api('PUT', `/api/maps/${map}/footprints`, { body: JSON.stringify(again.footprints), headers: { 'If-Match': `"${myVersion}"`, 'Content-Type': 'application/geo+json' } });
  assert.equal(put2.status, 200, put2.text);
  await page.getByTestId('save-button').click();
  await dialog.waitFor({ state: 'visible' });
  await page.getByTestId('conflict-reload').click();
  await page.waitForSelector('[data-testid=label-row][data-label="checkout"]');
  assert.equal(await page.locator('[data-testid=label-row][data-label="beverages"]').count(), 0, 'my unsaved rename was discarded');
  assert.equal(await page.getByTestId('save-state').getAttribute('data-version'), put2.data.version);
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'false');
  saved = env.readFootprints(map);
  assert.equal(saved.features.find((f) => f.properties.id === 'register').properties.label, 'checkout');
  await page.close();
});

test('history: an older saved version can be restored', T, async () => {
  const map = env.freshMap('history');
  const page = await env.openEditor(map);
  await page.locator('[data-testid=label-row][data-label="gum"]').getByTestId('label-rename').click();
  await page.getByTestId('label-rename-input').fill('chewing gum');
  await page.getByTestId('label-rename-input').press('Enter');
  const saved = await saveAndWait(page);
  assert.equal(env.readFootprints(map).features[0].properties.label, 'chewing gum');

  await page.getByTestId('history-button').click();
  const items = page.locator('[data-testid=history-list] li[data-version]');
  await items.first().waitFor();
  assert.equal(await items.count(), 2, 'the bundled version and the save');
  assert.equal(await items.first().getAttribute('data-version'), saved, 'newest first');
  await env.screenshot(page, 'editor-history');
  await items.nth(1).getByRole('button', { name: 'Restore' }).click();
  await page.waitForSelector('[data-testid=label-row][data-label="gum"]');
  assert.equal(env.readFootprints(map).features[0].properties.label, 'gum');
  const h = (await env.api('GET', `/api/maps/${map}/history`)).data;
  assert.equal(await page.getByTestId('save-state').getAttribute('data-version'), h.current);
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'false');
  await page.close();
});
