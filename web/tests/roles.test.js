// The label-only token in the editor: `vlgloc serve --edit-token E --label-token L`. With
// L the editor offers relabelling only, saves relabels, and a geometry change that slips
// through anyway is refused by the server (403 label_only) while the edit stays unsaved,
// not lost.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startEnv, clickMap } from './harness.js';

const EDIT = 'manager-edit-token';
const LABEL = 'floor-staff-label-token';

let env;
before(async () => {
  env = await startEnv({ serveArgs: ['--edit-token', EDIT, '--label-token', LABEL] });
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 120_000 };

test('label-only token: relabel and save; shapes cannot be changed, and the server says so', T, async () => {
  const map = env.freshMap('roles');
  const page = await env.openEditor(map);
  await page.evaluate((t) => sessionStorage.setItem('vlgloc-edit-token', t), LABEL);
  await page.reload();
  await page.waitForFunction((m) => document.body.dataset.map === m && document.body.dataset.role === 'label', map);
  assert.ok(await page.getByTestId('role-badge').isVisible(), 'the badge says labels only');
  for (const tool of ['tool-rectangle', 'tool-rotated', 'tool-polygon']) assert.ok(await page.getByTestId(tool).isDisabled(), `${tool} is off`);
  assert.ok(!(await page.getByTestId('tool-select').isDisabled()));
  assert.ok(await page.getByTestId('backdrop-button').isDisabled(), 'the floor plan needs the edit token');

  await clickMap(page, 5.4, 1.7);
  await page.waitForFunction(() => document.getElementById('footprint-id').textContent === 'gondola-1-south');
  assert.equal(await page.getByTestId('fp-duplicate').isVisible(), false, 'no geometry actions');
  assert.equal(await page.getByTestId('footprint-delete').isVisible(), false);
  await page.locator('[data-testid=palette-label][data-label="snack"]').click();
  const put = page.waitForResponse((r) => r.request().method() === 'PUT');
  await page.getByTestId('save-button').click();
  assert.equal((await put).status(), 200);
  await page.waitForFunction(() => document.getElementById('save-state').dataset.dirty === 'false');
  assert.equal(env.readFootprints(map).features[0].properties.label, 'snack');

  // A shape change that reaches the server anyway (here: through the page's own hook).
  await page.evaluate(() => {
    const f = window.vlgloc.doc.byId('register');
    f.getGeometry().translate(0.3, 0);
    window.vlgloc.doc.geometryChanged();
    window.vlgloc.undo.commit();
  });
  const refused = page.waitForResponse((r) => r.request().method() === 'PUT');
  await page.getByTestId('save-button').click();
  const res = await refused;
  assert.equal(res.status(), 403);
  assert.equal(res.headers()['content-type'], 'application/problem+json');
  const body = await res.json();
  assert.equal(body.error, 'label_only');
  const message = page.locator('[data-testid=message][data-kind=error]').last();
  await message.waitFor();
  assert.match(await message.textContent(), /label-only token may change labels only; this save also changes the shape of footprint "register"/);
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'true', 'the edit is kept, unsaved');
  const onDisk = env.readFootprints(map).features.find((f) => f.properties.id === 'register');
  assert.equal(onDisk.geometry.coordinates[0][0][0], 1.0, 'the register did not move on disk');
  await env.screenshot(page, 'roles-label-only-refused');

  // The edit token (entered from the More menu) saves it.
  page.once('dialog', (d) => d.accept(EDIT));
  await page.getByTestId('more-button').click();
  await page.getByTestId('token-button').click();
  await page.waitForFunction(() => document.body.dataset.role === 'edit');
  assert.ok(!(await page.getByTestId('tool-rectangle').isDisabled()));
  await page.getByTestId('save-button').click();
  await page.waitForFunction(() => document.getElementById('save-state').dataset.dirty === 'false');
  assert.ok(Math.abs(env.readFootprints(map).features.find((f) => f.properties.id === 'register').geometry.coordinates[0][0][0] - 1.3) < 1e-9);
  await page.close();
});
