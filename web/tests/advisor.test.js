// The map advisor in the editor, in headless Chromium against a real `vlgloc serve` on a copy
// of the demo store: the Localizability layer with its legend and the toolbar's coverage,
// recomputed after an edit before saving (what-if), the Advisor panel's suggestions
// (highlight, Apply as one undoable edit), and undoable exclusions with the exclude mode.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startEnv } from './harness.js';

let env;
before(async () => {
  env = await startEnv();
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 180_000 };

const isAdvise = (r) => r.url().endsWith('/advise') && r.request().method() === 'POST';

/** The lines of a streamed advice (the editor asks with `progress`: JSON lines). */
async function linesOf(res) {
  return (await res.text())
    .trim()
    .split('\n')
    .map((l) => JSON.parse(l));
}

/** A streamed advice's answer, its last line. */
const answerOf = async (res) => (await linesOf(res)).at(-1).answer;

/** Open the editor and wait for its first assessment. */
async function openAssessed(map) {
  const page = await env.context.newPage();
  page.on('pageerror', (e) => env.log.push(`[pageerror] ${e.message}\n`));
  const first = page.waitForResponse(isAdvise, { timeout: 60_000 });
  await page.goto(`${env.base}/#map=${encodeURIComponent(map)}`);
  await page.waitForFunction((m) => document.body.dataset.map === m, map, { timeout: 20_000 });
  const res = await first;
  assert.equal(res.status(), 200, await res.text());
  const answer = await answerOf(res);
  await page.waitForFunction((c) => document.getElementById('coverage').dataset.coverage === String(c), answer.coverage);
  return { page, answer };
}

const coverageText = (c) => `coverage ${Math.round(100 * c)}%`;

test('the Localizability layer, its legend and the coverage in the toolbar', T, async () => {
  const map = env.freshMap('layer');
  const { page, answer } = await openAssessed(map);
  assert.equal(await page.getByTestId('coverage').textContent(), coverageText(answer.coverage));
  const layer = await page.evaluate(() => {
    const l = window.vlgloc.view.localizabilityLayer;
    return { visible: l.getVisible(), extent: l.getSource()?.getImageExtent() };
  });
  assert.ok(layer.visible, 'layer shown');
  assert.deepEqual(layer.extent, answer.layer.extent);
  const legend = page.getByTestId('advisor-legend');
  assert.ok(await legend.isVisible());
  const stops = await page.getByTestId('advisor-legend-stop').evaluateAll((n) => n.map((x) => Number(x.dataset.error)));
  assert.deepEqual(stops, answer.legend.map((s) => s.error_m));
  assert.match(await legend.textContent(), /expected error/);
  await env.screenshot(page, 'advisor-layer');
  // The toggle hides layer and legend.
  await page.getByTestId('layer-localizability').uncheck();
  assert.equal(await page.evaluate(() => window.vlgloc.view.localizabilityLayer.getVisible()), false);
  assert.equal(await legend.isVisible(), false);
  await page.getByTestId('layer-localizability').check();
  assert.equal(await page.evaluate(() => window.vlgloc.view.localizabilityLayer.getVisible()), true);
  await page.close();
});

test('the layer is painted band by band as the server computes it, with the progress in the status', T, async () => {
  const map = env.freshMap('progress');
  const { page } = await openAssessed(map);
  // Count the layers the view is given during the next assessment.
  await page.evaluate(() => {
    const view = window.vlgloc.view;
    window.layersShown = [];
    const set = view.setLocalizability.bind(view);
    view.setLocalizability = (layer) => {
      window.layersShown.push(layer ? layer.png.length : 0);
      set(layer);
    };
    const status = document.getElementById('advisor-status');
    // Each change's value: lines that arrive together change it several times in one task,
    // and the observer hears them together, each record with the value it replaced.
    window.progressSeen = [];
    window.progressStatus = status;
    new MutationObserver((records) => window.progressSeen.push(...records.map((r) => r.oldValue))).observe(status, {
      attributes: true,
      attributeFilter: ['data-progress'],
      attributeOldValue: true,
    });
  });
  const next = page.waitForResponse(isAdvise);
  await page.evaluate(() => window.vlgloc.editor.select(window.vlgloc.doc.byId('drink-fridge-2')));
  await page.getByTestId('footprint-label').fill('beer');
  await page.getByTestId('footprint-label').press('Enter');
  const res = await next;
  assert.equal(res.request().postDataJSON().progress, true, 'the editor asks for the progress');
  const lines = await linesOf(res);
  const bands = lines.filter((l) => l.progress?.stage === 'layer');
  assert.ok(bands.length > 1, `${bands.length} bands`);
  const answer = lines.at(-1).answer;
  await page.waitForFunction((c) => document.getElementById('coverage').dataset.coverage === String(c), answer.coverage);
  const shown = await page.evaluate(() => window.layersShown);
  assert.ok(shown.length >= bands.length, `the view was given ${shown.length} layers for ${bands.length} bands`);
  const seen = await page.evaluate(() => [...window.progressSeen, window.progressStatus.dataset.progress]);
  assert.ok(seen.includes(`layer 1/${bands[0].progress.of}`), `progress seen: ${seen.join(', ')}`);
  await page.close();
});

test('an edit is assessed before it is saved (what-if)', T, async () => {
  const map = env.freshMap('whatif');
  const { page, answer } = await openAssessed(map);
  await page.evaluate(() => window.vlgloc.editor.select(window.vlgloc.doc.byId('drink-fridge-2')));
  const next = page.waitForResponse(isAdvise);
  await page.getByTestId('footprint-label').fill('beer');
  await page.getByTestId('footprint-label').press('Enter');
  const res = await next;
  const sent = res.request().postDataJSON();
  const relabeled = sent.footprints.features.find((f) => f.properties.id === 'drink-fridge-2');
  assert.equal(relabeled.properties.label, 'beer', 'the unsaved document is sent');
  const after = await answerOf(res);
  assert.equal(after.what_if, true);
  assert.equal(after.signatures_reused, true, 'a relabel casts no ray');
  assert.ok(after.mean_expected_error_m < answer.mean_expected_error_m, 'a distinct label for one fridge helps');
  await page.waitForFunction((c) => document.getElementById('coverage').dataset.coverage === String(c), after.coverage);
  assert.equal(await page.getByTestId('coverage').textContent(), coverageText(after.coverage));
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'true', 'nothing saved');
  assert.equal(env.readFootprints(map).features.find((f) => f.properties.id === 'drink-fridge-2').properties.label, 'drink');
  await page.close();
});

test('suggestions: click highlights their footprints, Apply is one undoable edit', T, async () => {
  const map = env.freshMap('suggest');
  const { page } = await openAssessed(map);
  const res = page.waitForResponse(isAdvise);
  await page.getByTestId('advisor-suggest').click();
  const answer = await answerOf(await res);
  assert.ok(answer.suggestions.length > 0, 'the demo store can be improved');
  const items = page.getByTestId('advisor-suggestion');
  await items.first().waitFor();
  assert.equal(await items.count(), answer.suggestions.length);
  const top = answer.suggestions[0];
  assert.match(await items.first().getByTestId('advisor-effect').textContent(), new RegExp(`→ ${Math.round(100 * top.coverage_after)}%`));
  assert.ok((await items.first().textContent()).includes(top.sentence.slice(0, 40)));

  await items.first().click();
  const highlighted = await page.evaluate(() => [...window.vlgloc.view.advisorIds]);
  assert.deepEqual(highlighted.sort(), [...top.footprints].sort());
  await env.screenshot(page, 'advisor-suggestions');

  const label = (id) => page.evaluate((i) => window.vlgloc.doc.byId(i).get('props').label, id);
  const before = {};
  for (const r of top.relabel) before[r.footprint] = await label(r.footprint);
  const reassessed = page.waitForResponse(isAdvise);
  await items.first().getByTestId('advisor-apply').click();
  for (const r of top.relabel) assert.equal(await label(r.footprint), r.label, `${r.footprint} relabeled`);
  const after = await answerOf(await reassessed);
  assert.ok(Math.abs(after.mean_expected_error_m - top.mean_expected_error_m_after) < 1e-9, 'the prediction is what the suggestion said');
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'true');

  await page.getByTestId('undo').click();
  for (const r of top.relabel) assert.equal(await label(r.footprint), before[r.footprint], `${r.footprint} back after one undo`);
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'false');
  await page.getByTestId('redo').click();
  for (const r of top.relabel) assert.equal(await label(r.footprint), r.label);
  await page.close();
});

test('excluding a label is undoable, and the exclude mode is sent', T, async () => {
  const map = env.freshMap('exclude');
  const { page } = await openAssessed(map);
  const box = page.locator('[data-testid=exclude-checkbox][data-label="snack"]');
  const reassessed = page.waitForResponse(isAdvise);
  await box.check();
  const sent = (await reassessed).request().postDataJSON();
  assert.deepEqual(sent.exclude_labels, ['snack'], 'the advisor assesses without snack');
  await page.getByTestId('undo').click();
  assert.equal(await box.isChecked(), false, 'undo restores the exclusion');
  await page.getByTestId('redo').click();
  assert.equal(await box.isChecked(), true);

  await page.waitForSelector('[data-testid=loc-frame] option[value="frame-02"]', { state: 'attached' });
  await page.getByTestId('loc-frame').selectOption('frame-02');
  await page.getByTestId('loc-hypotheses').selectOption('50000');
  await page.getByTestId('loc-mode').selectOption('vision');
  await page.getByTestId('loc-exclude-mode').selectOption('remove');
  const request = page.waitForRequest((r) => r.url().endsWith('/localize') && r.method() === 'POST');
  const response = page.waitForResponse((r) => r.url().endsWith('/localize'));
  await page.getByTestId('loc-run').click();
  const [req, res] = await Promise.all([request, response]);
  assert.equal(res.status(), 200, await res.text());
  assert.equal(req.postDataJSON().exclude_mode, 'remove');
  assert.deepEqual(req.postDataJSON().exclude_labels, ['snack']);
  assert.equal((await res.json()).exclude_mode, 'remove');
  await page.getByTestId('loc-result').waitFor({ state: 'visible' });
  assert.match(await page.getByTestId('loc-excluded').textContent(), /snack \(footprints removed\)/);
  await page.close();
});
