// The editor on a tablet: portrait 820 × 1180 and landscape 1180 × 820 with a touch screen
// (Playwright's hasTouch; every tap here is a touch event). Asserts that the controls a
// store worker needs lie inside the viewport and are not covered, that the map keeps at
// least half of the screen, and that the legend never lies over the map.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startEnv } from './harness.js';

let env;
before(async () => {
  env = await startEnv({ contextOptions: { hasTouch: true } });
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 180_000 };
export const SIZES = [
  { name: 'portrait', width: 820, height: 1180 },
  { name: 'landscape', width: 1180, height: 820 },
];

/** The element is inside the viewport and what a finger at its centre would touch. */
async function assertReachable(page, testid, what = testid) {
  const r = await page.evaluate((testid) => {
    const node = document.querySelector(`[data-testid="${testid}"]`);
    if (!node) return { missing: true };
    const b = node.getBoundingClientRect();
    const cx = b.left + b.width / 2;
    const cy = b.top + b.height / 2;
    const top = document.elementFromPoint(cx, cy);
    return {
      box: [b.left, b.top, b.right, b.bottom],
      vw: innerWidth,
      vh: innerHeight,
      onTop: !!top && (top === node || node.contains(top)),
      topIs: top ? `${top.tagName}#${top.id}.${top.className}` : null,
    };
  }, testid);
  assert.ok(!r.missing, `${what}: no element`);
  const [l, t, rr, b] = r.box;
  assert.ok(rr - l > 0 && b - t > 0, `${what} is displayed (${r.box})`);
  assert.ok(l >= 0 && t >= 0 && rr <= r.vw + 0.5 && b <= r.vh + 0.5, `${what} ${r.box.map(Math.round)} lies inside ${r.vw}×${r.vh}`);
  assert.ok(r.onTop, `${what} is not covered (a tap at its centre hits ${r.topIs})`);
  return r.box;
}

async function mapShare(page) {
  return page.evaluate(() => {
    const b = document.getElementById('map').getBoundingClientRect();
    const w = Math.max(0, Math.min(b.right, innerWidth) - Math.max(b.left, 0));
    const h = Math.max(0, Math.min(b.bottom, innerHeight) - Math.max(b.top, 0));
    return (w * h) / (innerWidth * innerHeight);
  });
}

const overlap = (a, b) => Math.max(0, Math.min(a[2], b[2]) - Math.max(a[0], b[0])) * Math.max(0, Math.min(a[3], b[3]) - Math.max(a[1], b[1]));

for (const size of SIZES) {
  test(`tablet ${size.name} ${size.width}×${size.height}: controls reachable, map ≥ half, panels as tabs`, T, async () => {
    const map = env.freshMap(`tablet-${size.name}`);
    const page = await env.openEditor(map, { viewport: { width: size.width, height: size.height } });
    assert.equal(await page.evaluate(() => document.body.dataset.layout), 'tablet');
    assert.ok(await page.evaluate(() => document.body.classList.contains('touch')), 'a touch screen gets finger-sized controls');
    for (const id of ['save-button', 'history-button', 'more-button', 'tool-select', 'tool-rectangle', 'tool-rotated', 'tool-polygon', 'tool-multi', 'undo', 'redo'])
      await assertReachable(page, id);
    // Touch targets are at least 40 px high.
    for (const id of ['save-button', 'tool-rectangle', 'undo']) {
      const b = await page.getByTestId(id).boundingBox();
      assert.ok(b.height >= 40, `${id} is ${b.height} px high`);
    }
    const share = await mapShare(page);
    assert.ok(share >= 0.5, `the map covers ${(share * 100).toFixed(1)}% of the viewport`);
    await env.screenshot(page, `tablet-${size.name}-labels`);

    // Each panel is a tab; its primary control is reachable when its tab is shown.
    await page.getByTestId('sheet-tab-labels').tap();
    await assertReachable(page, 'label-search');
    await page.getByTestId('sheet-tab-localize').tap();
    assert.equal(await page.getByTestId('label-panel').isVisible(), false, 'one panel at a time');
    await assertReachable(page, 'loc-run', 'Run localization');
    await assertReachable(page, 'loc-frame');
    // The advisor: its tab, its primary button, the layer toggle and the coverage figure.
    await page.getByTestId('sheet-tab-advisor').tap();
    assert.equal(await page.getByTestId('localize-panel').isVisible(), false, 'one panel at a time');
    await assertReachable(page, 'advisor-suggest', 'Suggest edits');
    await assertReachable(page, 'layer-localizability', 'the Localizability toggle');
    await page.waitForFunction(() => document.getElementById('coverage').dataset.coverage !== undefined, null, { timeout: 60_000 });
    await assertReachable(page, 'coverage', 'the coverage figure');
    assert.ok(await page.getByTestId('advisor-legend').isVisible(), 'the localizability legend is in the Advisor tab');
    // The Track panel: its tab, the source and the Play button.
    await page.getByTestId('sheet-tab-track').tap();
    assert.equal(await page.getByTestId('advisor-panel').isVisible(), false, 'one panel at a time');
    await assertReachable(page, 'track-source');
    await assertReachable(page, 'track-play', 'Play');
    await assertReachable(page, 'track-reset', 'Reset');
    assert.ok((await mapShare(page)) >= 0.5, 'the map keeps half the screen with the Track tab open');
    await page.getByTestId('sheet-tab-localize').tap();
    await page.waitForTimeout(300); // the sheet's height changed: let the map take its new size

    // Selecting a footprint by tapping it brings the footprint tab with the palette.
    const [px, py] = await page.evaluate(() => window.vlgloc.pixelOf(5.4, 1.7)); // gondola-1-south, gum
    const mapBox = await page.locator('#map').boundingBox();
    await page.touchscreen.tap(mapBox.x + px, mapBox.y + py);
    await page.waitForFunction(() => document.getElementById('footprint-id').textContent === 'gondola-1-south');
    assert.equal(await page.getByTestId('footprint-panel').isVisible(), true);
    await assertReachable(page, 'footprint-apply', 'Apply');
    await assertReachable(page, 'footprint-label');
    await page.locator('[data-testid=palette-label]').first().waitFor();
    await assertReachable(page, 'palette-label', 'the first label of the palette');
    await env.screenshot(page, `tablet-${size.name}-footprint`);

    // Collapsing the sheet gives the map more room; a tab opens it again.
    const before = await mapShare(page);
    await page.getByTestId('sheet-toggle').tap();
    await page.waitForFunction(() => document.body.dataset.sheet === 'collapsed');
    await page.waitForTimeout(100);
    const collapsed = await mapShare(page);
    assert.ok(collapsed > before + 0.05, `collapsed: map ${(collapsed * 100).toFixed(1)}% > ${(before * 100).toFixed(1)}%`);
    await assertReachable(page, 'save-button');
    await page.getByTestId('sheet-tab-localize').tap();
    await page.waitForFunction(() => document.body.dataset.sheet === 'open');

    // A localization: the legend appears below the map, never over it, and collapses.
    await page.getByTestId('loc-hypotheses').selectOption('50000');
    await page.getByTestId('loc-frame').selectOption('frame-02');
    await page.getByTestId('loc-run').tap();
    await page.getByTestId('loc-result').waitFor({ state: 'visible', timeout: 60_000 });
    await page.getByTestId('legend-bar').waitFor({ state: 'visible' });
    const legend = await assertReachable(page, 'map-legend', 'the legend');
    const mapRect = await page.evaluate(() => {
      const b = document.getElementById('map').getBoundingClientRect();
      return [b.left, b.top, b.right, b.bottom];
    });
    assert.equal(overlap(legend, mapRect), 0, `legend ${legend} does not overlap the map ${mapRect}`);
    const withLegend = await mapShare(page);
    assert.ok(withLegend >= 0.5, `with the result shown the map still covers ${(withLegend * 100).toFixed(1)}%`);
    await env.screenshot(page, `tablet-${size.name}-localized`);
    await page.getByTestId('legend-toggle').tap();
    assert.equal(await page.getByTestId('map-legend').isVisible(), false, 'the legend collapses');
    await assertReachable(page, 'legend-toggle');
    await assertReachable(page, 'save-button');
    await assertReachable(page, 'history-button');

    // The More menu opens inside the viewport.
    await page.getByTestId('more-button').tap();
    await assertReachable(page, 'reload-button');
    await assertReachable(page, 'export-button');
    await assertReachable(page, 'export-pdf-button');
    await page.close();
  });
}

test('a desktop window keeps the three columns', T, async () => {
  const map = env.freshMap('desktop');
  const page = await env.openEditor(map, { viewport: { width: 1600, height: 1000 } });
  assert.equal(await page.evaluate(() => document.body.dataset.layout), 'desktop');
  assert.equal(await page.getByTestId('sheet').isVisible(), false);
  assert.equal(await page.evaluate(() => document.getElementById('label-panel').parentElement.id), 'left-panel');
  assert.equal(await page.evaluate(() => document.getElementById('localize-panel').parentElement.id), 'right-panel');
  for (const id of ['label-panel', 'footprint-panel', 'localize-panel']) assert.ok(await page.getByTestId(id).isVisible(), id);
  // Narrowing the window turns the columns into tabs, widening brings them back.
  await page.setViewportSize({ width: 1000, height: 700 });
  await page.waitForFunction(() => document.body.dataset.layout === 'tablet');
  assert.equal(await page.evaluate(() => document.getElementById('label-panel').parentElement.id), 'sheet-body');
  await page.setViewportSize({ width: 1600, height: 1000 });
  await page.waitForFunction(() => document.body.dataset.layout === 'desktop');
  assert.equal(await page.evaluate(() => document.getElementById('footprint-panel').parentElement.id), 'right-panel');
  await page.close();
});

test('a phone in landscape (844 × 390): one row of tool icons, controls reachable, map ≥ half', T, async () => {
  const map = env.freshMap('phone');
  const page = await env.openEditor(map, { viewport: { width: 844, height: 390 } });
  assert.equal(await page.evaluate(() => document.body.dataset.layout), 'tablet');
  for (const id of ['save-button', 'history-button', 'more-button', 'tool-select', 'tool-rectangle', 'tool-rotated', 'tool-polygon', 'tool-multi', 'undo', 'redo', 'sheet-tab-localize', 'sheet-tab-track'])
    await assertReachable(page, id);
  const top = await page.evaluate(() => document.getElementById('topbar').getBoundingClientRect().height);
  assert.ok(top < 70, `the top bar is one row (${top} px)`);
  const share = await mapShare(page);
  assert.ok(share >= 0.5, `the map covers ${(share * 100).toFixed(1)}%`);
  await page.getByTestId('sheet-tab-localize').tap();
  await assertReachable(page, 'loc-run', 'Run localization');
  await env.screenshot(page, 'phone-landscape');
  await page.close();
});
