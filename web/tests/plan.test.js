// Issue 36, item 2: a store plan (CSV) imported from the editor's ⋯ More menu. Choosing the
// file runs a dry run on the server (nothing written) whose preview counts the footprints
// added, replaced, unchanged and removed; Merge recomputes it; Import saves it as a new
// version and reloads the map document. A bad row is shown with its line and column in the
// file's own name, and nothing is written.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startEnv, REPO } from './harness.js';

let env;
before(async () => {
  env = await startEnv();
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 120_000 };
const EXAMPLE = fs.readFileSync(path.join(REPO, 'maps', 'demo-store', 'plan.csv'));

const count = (page, kind) => page.getByTestId(`plan-${kind}`).getAttribute('data-count').then(Number);

async function openPlanDialog(page) {
  await page.getByTestId('more-button').click();
  await page.getByTestId('plan-button').click();
  await page.getByTestId('plan-dialog').waitFor({ state: 'visible' });
}

test('preview a store plan, merge or replace, import it and see the map reloaded', T, async () => {
  const map = env.freshMap('plan');
  const page = await env.openEditor(map);
  const before = fs.readFileSync(path.join(env.mapsDir, map, 'footprints.geojson'), 'utf8');
  const versionBefore = await page.evaluate(() => window.vlgloc.doc.version);
  await openPlanDialog(page);
  assert.ok(await page.getByTestId('plan-import').isDisabled(), 'nothing to import before a plan is chosen');

  await page.getByTestId('plan-file').setInputFiles({ name: 'store.csv', mimeType: 'text/csv', buffer: EXAMPLE });
  await page.waitForFunction(() => document.getElementById('plan-summary').dataset.state === 'ready');
  const text = await page.getByTestId('plan-summary').textContent();
  assert.match(text, /store\.csv: 9 fixtures → 13 footprints, replacing all 13 footprints/);
  assert.deepEqual(
    [await count(page, 'added'), await count(page, 'replaced'), await count(page, 'unchanged'), await count(page, 'removed')],
    [13, 0, 0, 13],
  );
  assert.equal(fs.readFileSync(path.join(env.mapsDir, map, 'footprints.geojson'), 'utf8'), before, 'a preview writes nothing');
  assert.ok(!fs.existsSync(path.join(env.mapsDir, map, '.history')));

  // Merge: the demo store's own footprints stay.
  await page.getByTestId('plan-merge').check();
  await page.waitForFunction(() => /merging/.test(document.getElementById('plan-summary').textContent) && document.getElementById('plan-summary').dataset.state === 'ready');
  assert.match(await page.getByTestId('plan-summary').textContent(), /merging: the 13 other footprints stay/);
  assert.equal(await count(page, 'removed'), 0);
  assert.equal(await count(page, 'added'), 13);
  await page.getByTestId('plan-merge').uncheck();
  await page.waitForFunction(() => /replacing/.test(document.getElementById('plan-summary').textContent) && document.getElementById('plan-summary').dataset.state === 'ready');
  await env.screenshot(page, 'plan-import-preview');

  await page.getByTestId('plan-import').click();
  await page.getByTestId('plan-dialog').waitFor({ state: 'hidden' });
  await page.waitForFunction((v) => window.vlgloc.doc.version && window.vlgloc.doc.version !== v, versionBefore);
  assert.equal(await page.evaluate(() => window.vlgloc.featureCount()), 13);
  assert.ok(await page.evaluate(() => !!window.vlgloc.doc.byId('gondola-1-front-1')), 'the plan is the map document now');
  assert.ok(await page.evaluate(() => !window.vlgloc.doc.byId('gondola-1-south')));
  const saved = env.readFootprints(map);
  assert.deepEqual(
    saved.features.map((f) => f.properties.id).slice(0, 2),
    ['gondola-1-front-1', 'gondola-1-back-1'],
  );
  assert.equal(saved.features[0].properties.planogram, 'PG-101', 'extra columns are properties');
  const server = await env.api('GET', `/api/maps/${map}`);
  assert.equal(await page.evaluate(() => window.vlgloc.doc.version), server.data.version);
  assert.match(await page.getByTestId('save-state').textContent(), /saved/);
  assert.match(await page.getByTestId('messages').textContent(), /Imported store\.csv: 13 added, 0 replaced, 13 removed/);

  // The same plan again: nothing to import.
  await openPlanDialog(page);
  await page.getByTestId('plan-file').setInputFiles({ name: 'store.csv', mimeType: 'text/csv', buffer: EXAMPLE });
  await page.waitForFunction(() => document.getElementById('plan-summary').dataset.state === 'ready');
  assert.equal(await count(page, 'unchanged'), 13);
  assert.ok(await page.getByTestId('plan-import').isDisabled());
  assert.match(await page.getByTestId('plan-summary').textContent(), /nothing to import/);
  await page.getByTestId('plan-cancel').click();
  await page.close();
});

test('a bad row is shown with its line and column, and nothing is written', T, async () => {
  const map = env.freshMap('plan-bad');
  const page = await env.openEditor(map);
  const before = fs.readFileSync(path.join(env.mapsDir, map, 'footprints.geojson'), 'utf8');
  await openPlanDialog(page);
  const bad = Buffer.from('id,x,y,length_m,depth_m,angle_deg,front,back\ng1,5,2,4,0.8,0,a,b\ng2,5,4,4,abc,0,a,b\n');
  await page.getByTestId('plan-file').setInputFiles({ name: 'shop.csv', mimeType: 'text/csv', buffer: bad });
  await page.waitForFunction(() => document.getElementById('plan-summary').dataset.state === 'error');
  assert.equal(
    await page.getByTestId('plan-summary').textContent(),
    'Cannot import: shop.csv line 3, column depth_m: "abc" is not a number',
  );
  assert.ok(await page.getByTestId('plan-import').isDisabled());
  assert.equal(fs.readFileSync(path.join(env.mapsDir, map, 'footprints.geojson'), 'utf8'), before);
  await page.getByTestId('plan-cancel').click();
  await page.close();
});
