// The edits a store needs, with the mouse on a desktop window: multi-select (Shift+click,
// Shift+drag) with one relabel for all, rotate, square up, duplicate, a row of copies,
// split a gondola into its two faces. Each is one undo step, and what is saved (through
// the versioned If-Match save) is read back from disk.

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

const T = { timeout: 180_000 };
const near = (a, b, tol = 1e-6) => Math.abs(a - b) <= tol;

const selected = (page) => page.evaluate(() => window.vlgloc.editor.selectedAll().map((f) => f.get('props').id).sort());
const feature = (page, id) => page.evaluate((id) => window.vlgloc.doc.byId(id) && { props: window.vlgloc.doc.byId(id).get('props'), coords: window.vlgloc.doc.byId(id).getGeometry().getCoordinates() }, id);
const box = (f) => bbox({ geometry: { coordinates: f.coords } });
async function shiftClick(page, x, y) {
  await page.keyboard.down('Shift');
  await clickMap(page, x, y);
  await page.keyboard.up('Shift');
}
const count = (page) => page.evaluate(() => window.vlgloc.featureCount());

async function saveAndWait(page) {
  await page.getByTestId('save-button').click();
  await page.waitForFunction(() => document.getElementById('save-state').dataset.dirty === 'false' && !document.getElementById('save-state').textContent.includes('saving'));
}

test('multi-select by Shift+click and Shift+drag; one palette tap relabels all, one undo reverts all', T, async () => {
  const map = env.freshMap('multi');
  const page = await env.openEditor(map);
  await clickMap(page, 5.4, 1.7); // gondola-1-south (gum)
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length === 1);
  await shiftClick(page, 5.4, 2.1); // gondola-1-north (chocolate)
  await shiftClick(page, 5.4, 3.4); // gondola-2-south (snack)
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length === 3);
  assert.deepEqual(await selected(page), ['gondola-1-north', 'gondola-1-south', 'gondola-2-south']);
  assert.equal(await page.getByTestId('footprint-count').textContent(), '3 selected');
  assert.equal(await page.locator('#footprint-id-row').isVisible(), false, 'no single id for several');
  assert.equal(await page.getByTestId('fp-split').isVisible(), false, 'split is for one footprint');
  assert.match(await page.getByTestId('footprint-label').getAttribute('placeholder'), /3 different labels/);
  await page.locator('[data-testid=palette-label][data-label="bread"]').click();
  for (const id of ['gondola-1-north', 'gondola-1-south', 'gondola-2-south']) assert.equal((await feature(page, id)).props.label, 'bread', id);
  await env.screenshot(page, 'store-multi-relabel');
  await page.locator('#map').focus();
  await page.keyboard.press('Control+z');
  assert.equal((await feature(page, 'gondola-1-south')).props.label, 'gum');
  assert.equal((await feature(page, 'gondola-1-north')).props.label, 'chocolate');
  assert.equal((await feature(page, 'gondola-2-south')).props.label, 'snack', 'one undo step for the whole relabel');
  // Shift+click again takes one out.
  await shiftClick(page, 5.4, 2.1);
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length === 2);

  // Shift+drag a box over gondola 2 (both faces) and nothing else.
  await page.waitForTimeout(350); // not a double click
  await clickMap(page, 9.0, 0.6); // empty: deselect
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length === 0);
  const [ax, ay] = await mapPixel(page, 3.0, 3.0);
  const [bx, by] = await mapPixel(page, 8.0, 4.2);
  await page.keyboard.down('Shift');
  await page.mouse.move(ax, ay);
  await page.mouse.down();
  await page.mouse.move(bx, by, { steps: 8 });
  await page.mouse.up();
  await page.keyboard.up('Shift');
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length > 0);
  assert.deepEqual(await selected(page), ['gondola-2-north', 'gondola-2-south']);
  const diff = await page.evaluate(() => {
    const saved = JSON.parse(window.vlgloc.doc.savedSnapshot);
    const now = JSON.parse(window.vlgloc.doc.snapshot());
    return now.filter((f, i) => JSON.stringify(f) !== JSON.stringify(saved[i])).map((f) => JSON.stringify(f.geometry.coordinates));
  });
  assert.deepEqual(diff, [], 'selecting changes nothing');
  await page.close();
});

test('rotate, square up, duplicate and a row of copies, each undoable, saved', T, async () => {
  const map = env.freshMap('shapes');
  const page = await env.openEditor(map);
  await clickMap(page, 5.4, 1.7); // gondola-1-south: x 3.2…7.6, y 1.5…1.9
  await page.waitForFunction(() => document.getElementById('footprint-id').textContent === 'gondola-1-south');

  // Rotate 90° about its centre (5.4, 1.7): 0.4 m wide, 4.4 m tall.
  await page.getByTestId('fp-rotate-ccw').click();
  let b = box(await feature(page, 'gondola-1-south'));
  assert.ok(near(b[0], 5.2) && near(b[2], 5.6) && near(b[1], -0.5) && near(b[3], 3.9), `rotated bbox ${b}`);
  assert.match(await page.getByTestId('footprint-size').textContent(), /4\.40 m × 0\.40 m/);
  await page.getByTestId('undo').click();
  b = box(await feature(page, 'gondola-1-south'));
  assert.ok(near(b[0], 3.2) && near(b[3], 1.9), 'undo restores it');

  // Duplicate: the copy lies 0.4 + 0.5 m across the long side, with the same properties.
  await page.getByTestId('fp-duplicate').click();
  assert.equal(await count(page), 14);
  const [copyId] = await selected(page);
  assert.notEqual(copyId, 'gondola-1-south');
  const copy = await feature(page, copyId);
  assert.equal(copy.props.label, 'gum');
  b = box(copy);
  assert.ok(near(b[0], 3.2) && near(b[2], 7.6) && near(b[1], 2.4) && near(b[3], 2.8), `duplicate bbox ${b}`);
  await page.getByTestId('undo').click();
  assert.equal(await count(page), 13);

  // A row: 4 in the row (3 copies) 1.6 m apart, across the long side.
  await clickMap(page, 5.4, 1.7);
  await page.waitForFunction(() => document.getElementById('footprint-id').textContent === 'gondola-1-south');
  await page.locator('#fp-array-box summary').click();
  await page.getByTestId('fp-array-count').fill('4');
  await page.getByTestId('fp-array-spacing').fill('-0.5');
  await page.getByTestId('fp-array').click();
  assert.equal(await count(page), 16, 'three copies');
  const row = await page.evaluate(() => window.vlgloc.editor.selectedAll().map((f) => f.getGeometry().getExtent()[1]).sort((a, b) => a - b));
  assert.deepEqual(row.map((y) => y.toFixed(3)), ['0.000', '0.500', '1.000'], `rows at y ${row}`);
  await env.screenshot(page, 'store-array');
  await page.getByTestId('undo').click();
  assert.equal(await count(page), 13, 'the whole row is one undo step');

  // Square up a skewed quadrilateral drawn as a polygon.
  await page.getByTestId('tool-polygon').click();
  for (const p of [[0.3, 4.6], [1.0, 4.65], [1.03, 5.5], [0.28, 5.44]]) await clickMap(page, ...p);
  await clickMap(page, 0.3, 4.6);
  await page.waitForFunction(() => window.vlgloc.featureCount() === 14);
  const quad = await page.getByTestId('footprint-id').textContent();
  await page.getByTestId('footprint-label').fill('magazines');
  await page.getByTestId('footprint-label').press('Enter');
  await page.getByTestId('fp-square').click();
  const r = (await feature(page, quad)).coords[0].slice(0, -1);
  assert.equal(r.length, 4);
  for (let i = 0; i < 4; i++) {
    const [p, q, s] = [r[i], r[(i + 1) % 4], r[(i + 2) % 4]];
    const dot = (q[0] - p[0]) * (s[0] - q[0]) + (q[1] - p[1]) * (s[1] - q[1]);
    assert.ok(Math.abs(dot) < 1e-9, `corner ${i} is a right angle (${dot})`);
  }
  await saveAndWait(page);
  const saved = env.readFootprints(map).features.find((f) => f.properties.id === quad);
  assert.equal(saved.properties.label, 'magazines');
  const ring = saved.geometry.coordinates[0];
  const [p, q, s] = ring;
  assert.ok(Math.abs((q[0] - p[0]) * (s[0] - q[0]) + (q[1] - p[1]) * (s[1] - q[1])) < 1e-5, 'saved squared');
  await page.close();
});

test('split a gondola into its two faces, one label each; undo brings the gondola back', T, async () => {
  const map = env.freshMap('split');
  const page = await env.openEditor(map);
  await drawRectangle(page, [3.5, 0.4], [5.5, 1.2]);
  await page.waitForFunction(() => window.vlgloc.featureCount() === 14);
  const whole = await page.getByTestId('footprint-id').textContent();
  await page.getByTestId('footprint-label').fill('pasta');
  await page.getByTestId('footprint-label').press('Enter');
  await page.getByTestId('fp-split').click();
  assert.equal(await count(page), 15, 'one footprint became two');
  assert.equal(await feature(page, whole), null);
  const [second] = await selected(page);
  // The second face is selected alone: one tap on the palette labels it.
  await page.locator('[data-testid=palette-label][data-label="snack"]').click();
  const faces = await page.evaluate(() => window.vlgloc.geojson().features.filter((f) => ['pasta', 'snack'].includes(f.properties.label) && f.geometry.coordinates[0].every(([, y]) => y <= 1.2 + 1e-9)));
  assert.equal(faces.length, 2);
  const byLabel = Object.fromEntries(faces.map((f) => [f.properties.label, bbox(f)]));
  assert.ok(byLabel.pasta && byLabel.snack, JSON.stringify(byLabel));
  // The long side runs along x: the faces are the north and south halves, 2.0 × 0.4 each.
  const halves = Object.values(byLabel).sort((a, b) => a[1] - b[1]);
  assert.ok(near(halves[0][1], 0.4, 0.02) && near(halves[0][3], 0.8, 0.02) && near(halves[1][1], 0.8, 0.02) && near(halves[1][3], 1.2, 0.02) && near(halves[0][3], halves[1][1], 1e-6), JSON.stringify(halves));
  assert.ok(halves.every((h) => near(h[0], 3.5, 0.02) && near(h[2], 5.5, 0.02)));
  assert.equal((await feature(page, second)).props.label, 'snack');
  await saveAndWait(page);
  const saved = env.readFootprints(map).features;
  assert.equal(saved.length, 15);
  assert.ok(saved.some((f) => f.properties.label === 'pasta') && saved.some((f) => f.properties.id === second && f.properties.label === 'snack'));
  await page.locator('#map').focus();
  await page.keyboard.press('Control+z'); // the label
  await page.keyboard.press('Control+z'); // the split
  assert.equal(await count(page), 14);
  assert.equal((await feature(page, whole)).props.label, 'pasta', 'undo brings the whole gondola back');
  await page.close();
});
