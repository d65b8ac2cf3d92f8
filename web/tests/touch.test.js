// Touch editing on a tablet (820 × 1180, hasTouch): every gesture here is a touch event —
// Playwright's touchscreen.tap, or raw Input.dispatchTouchEvent through the DevTools
// protocol for drags, long presses and two-finger pinches — never a mouse event.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startEnv, bbox } from './harness.js';

let env;
before(async () => {
  env = await startEnv({ contextOptions: { hasTouch: true } });
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 180_000 };
const VIEWPORT = { width: 820, height: 1180 };
const near = (a, b, tol = 0.06) => Math.abs(a - b) <= tol;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/** Page pixel of map coordinates. */
async function px(page, x, y) {
  const box = await page.locator('#map').boundingBox();
  const [u, v] = await page.evaluate(([x, y]) => window.vlgloc.pixelOf(x, y), [x, y]);
  return [box.x + u, box.y + v];
}

/** Raw touch input: fingers down, moved (in steps) and lifted. */
async function fingers(page) {
  const cdp = await page.context().newCDPSession(page);
  const send = (type, points) =>
    cdp.send('Input.dispatchTouchEvent', { type, touchPoints: points.map(([x, y], id) => ({ x, y, id, radiusX: 4, radiusY: 4, force: 1 })) });
  return {
    down: (points) => send('touchStart', points),
    async move(from, to, steps = 10) {
      for (let k = 1; k <= steps; k++) {
        const t = k / steps;
        await send('touchMove', from.map(([x, y], i) => [x + (to[i][0] - x) * t, y + (to[i][1] - y) * t]));
        await sleep(16);
      }
    },
    up: () => send('touchEnd', []),
  };
}

async function tapMap(page, x, y) {
  const [u, v] = await px(page, x, y);
  await page.touchscreen.tap(u, v);
}

const ring = (page, id) => page.evaluate((id) => window.vlgloc.doc.byId(id).getGeometry().getCoordinates()[0], id);
const count = (page) => page.evaluate(() => window.vlgloc.featureCount());
const selectedIds = (page) => page.evaluate(() => window.vlgloc.editor.selectedAll().map((f) => f.get('props').id));

test('tap to select, tap-tap a rectangle, one-tap label from the palette, one-tap undo, save', T, async () => {
  const map = env.freshMap('touch-draw');
  const page = await env.openEditor(map, { viewport: VIEWPORT });
  await tapMap(page, 5.4, 1.7);
  await page.waitForFunction(() => document.getElementById('footprint-id').textContent === 'gondola-1-south');
  await tapMap(page, 0.5, 6.0); // an empty spot deselects
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length === 0);

  await page.getByTestId('tool-rectangle').tap();
  await tapMap(page, 8.4, 4.4);
  await sleep(300);
  await tapMap(page, 8.9, 4.7);
  await page.waitForFunction(() => window.vlgloc.featureCount() === 14);
  const id = await page.getByTestId('footprint-id').textContent();
  const [x0, y0, x1, y1] = bbox({ geometry: { coordinates: [await ring(page, id)] } });
  assert.ok(near(x0, 8.4) && near(y0, 4.4) && near(x1, 8.9) && near(y1, 4.7), `tap-tap rectangle ${[x0, y0, x1, y1]}`);
  // The footprint tab is up with the palette: one tap labels it.
  await page.locator('[data-testid=palette-label][data-label="drink"]').tap();
  assert.equal(await page.evaluate((id) => window.vlgloc.doc.byId(id).get('props').label, id), 'drink');
  await page.getByTestId('undo').tap();
  assert.equal(await page.evaluate((id) => window.vlgloc.doc.byId(id).get('props').label, id), 'unlabeled', 'one tap undoes the relabel');
  await page.getByTestId('redo').tap();
  await page.getByTestId('save-button').tap();
  await page.waitForFunction(() => document.getElementById('save-state').dataset.dirty === 'false');
  const saved = env.readFootprints(map).features.find((f) => f.properties.id === id);
  assert.equal(saved.properties.label, 'drink');
  await page.close();
});

test('rotated rectangle by three taps, with the live length while drawing', T, async () => {
  const map = env.freshMap('touch-rotated');
  const page = await env.openEditor(map, { viewport: VIEWPORT });
  // Snapping off (the More menu), so the taps land exactly where they are.
  await page.getByTestId('more-button').tap();
  await page.getByTestId('snap-toggle').tap();
  assert.equal(await page.getByTestId('snap-toggle').isChecked(), false);
  await page.getByTestId('more-button').tap();
  await page.getByTestId('tool-rotated').tap();
  await tapMap(page, 1.0, 4.0);
  await sleep(300);
  await tapMap(page, 2.6, 5.2); // a long side of 2.0 m at atan2(1.2, 1.6) = 36.87°
  await sleep(300);
  const measure = await page.getByTestId('map-measure').textContent();
  assert.match(measure, /2\.00 m/, `live length while drawing: ${measure}`);
  await tapMap(page, 2.3, 5.6); // 0.5 m to the left of that side
  await page.waitForFunction(() => window.vlgloc.featureCount() === 14);
  const id = await page.getByTestId('footprint-id').textContent();
  const r = (await ring(page, id)).slice(0, 4);
  const side = (a, b) => Math.hypot(b[0] - a[0], b[1] - a[1]);
  const sides = [side(r[0], r[1]), side(r[1], r[2]), side(r[2], r[3]), side(r[3], r[0])].sort((a, b) => a - b);
  assert.ok(near(sides[0], 0.5, 0.04) && near(sides[1], 0.5, 0.04) && near(sides[2], 2.0, 0.04) && near(sides[3], 2.0, 0.04), `sides ${sides}`);
  const dot = (r[1][0] - r[0][0]) * (r[2][0] - r[1][0]) + (r[1][1] - r[0][1]) * (r[2][1] - r[1][1]);
  assert.ok(Math.abs(dot) < 1e-6, 'right angles');
  assert.match(await page.getByTestId('footprint-size').textContent(), /2\.00 m × 0\.50 m · 1\.00 m² · 37°/);
  await env.screenshot(page, 'touch-rotated-rectangle');
  await page.close();
});

test('drag a vertex with a finger: the handle is finger-sized', T, async () => {
  const map = env.freshMap('touch-vertex');
  const page = await env.openEditor(map, { viewport: VIEWPORT });
  await tapMap(page, 5.4, 1.7); // gondola-1-south: x 3.2…7.6, y 1.5…1.9
  await page.waitForFunction(() => document.getElementById('footprint-id').textContent === 'gondola-1-south');
  await sleep(300);
  // Put the finger 18 px beside the (7.6, 1.5) corner — a mouse would need to be within 8.
  const [cx, cy] = await px(page, 7.6, 1.5);
  const start = [cx + 13, cy + 12];
  const [tx, ty] = await px(page, 8.0, 1.2);
  const f = await fingers(page);
  await f.down([start]);
  await f.move([start], [[tx + 13, ty + 12]]);
  await f.up();
  await page.waitForTimeout(100);
  const r = await ring(page, 'gondola-1-south');
  assert.ok(!r.some(([x, y]) => near(x, 7.6, 0.01) && near(y, 1.5, 0.01)), `the corner left (7.6, 1.5): ${JSON.stringify(r)}`);
  // The vertex follows the finger: it ends under the lifted finger.
  const box = await page.locator('#map').boundingBox();
  const [ex, ey] = await page.evaluate(([u, v]) => window.vlgloc.view.map.getCoordinateFromPixel([u, v]), [tx + 13 - box.x, ty + 12 - box.y]);
  assert.ok(r.some(([x, y]) => near(x, ex, 0.03) && near(y, ey, 0.03)), `the corner moved to the finger at (${ex}, ${ey}): ${JSON.stringify(r)}`);
  assert.equal(r.length, 5, 'moved, not inserted');
  await page.getByTestId('undo').tap();
  const back = await ring(page, 'gondola-1-south');
  assert.ok(back.some(([x, y]) => near(x, 7.6, 1e-9) && near(y, 1.5, 1e-9)), 'one tap on undo puts it back');
  await page.close();
});

test('long press opens the context actions; duplicate from there', T, async () => {
  const map = env.freshMap('touch-longpress');
  const page = await env.openEditor(map, { viewport: VIEWPORT });
  const [x, y] = await px(page, 5.4, 2.2); // gondola-1-north (chocolate)
  const f = await fingers(page);
  await f.down([[x, y]]);
  await sleep(800);
  await page.getByTestId('context-menu').waitFor({ state: 'visible' });
  await f.up();
  assert.deepEqual(await selectedIds(page), ['gondola-1-north'], 'the long-pressed footprint is selected');
  await sleep(400);
  assert.ok(await page.getByTestId('context-menu').isVisible(), 'lifting the finger keeps the menu open');
  await env.screenshot(page, 'touch-context-menu');
  const items = await page.locator('[data-testid=context-menu] button').allTextContents();
  assert.deepEqual(items, ['Label…', 'Duplicate', 'Row of copies…', 'Rotate 90°', 'Square up', 'Split into 2 faces', 'Delete']);
  assert.ok(!(await page.getByTestId('context-menu').textContent()).includes('null'));
  const menuBox = await page.getByTestId('context-menu').boundingBox();
  assert.ok(menuBox.x >= 0 && menuBox.y >= 0 && menuBox.x + menuBox.width <= VIEWPORT.width && menuBox.y + menuBox.height <= VIEWPORT.height, 'the menu is on screen');
  await page.getByTestId('ctx-duplicate').tap();
  assert.equal(await count(page), 14);
  assert.equal(await page.getByTestId('context-menu').isVisible(), false);
  const copy = (await selectedIds(page))[0];
  assert.notEqual(copy, 'gondola-1-north');
  const props = await page.evaluate((id) => window.vlgloc.doc.byId(id).get('props'), copy);
  assert.equal(props.label, 'chocolate');
  // A moving finger is a pan, not a long press.
  const g = await fingers(page);
  await g.down([[x, y]]);
  await g.move([[x, y]], [[x + 60, y + 40]], 6);
  await sleep(700);
  await g.up();
  assert.equal(await page.getByTestId('context-menu').isVisible(), false, 'no menu after a drag');
  await page.close();
});

test('two fingers pan and zoom and never edit, even starting on the selected footprint or while drawing', T, async () => {
  const map = env.freshMap('touch-pinch');
  const page = await env.openEditor(map, { viewport: VIEWPORT });
  await tapMap(page, 5.4, 1.7);
  await page.waitForFunction(() => document.getElementById('footprint-id').textContent === 'gondola-1-south');
  await sleep(300);
  const before = await page.evaluate(() => window.vlgloc.doc.snapshot());
  const res0 = await page.evaluate(() => window.vlgloc.view.map.getView().getResolution());
  // Finger 1 lands on the selected gondola (which would start dragging it), finger 2 follows.
  const [a0, a1] = await px(page, 5.0, 1.7);
  const [b0, b1] = await px(page, 6.0, 1.7);
  const f = await fingers(page);
  await f.down([[a0, a1]]);
  await sleep(30);
  await f.down([[a0, a1], [b0, b1]]);
  await f.move([[a0, a1], [b0, b1]], [[a0 - 80, a1 + 60], [b0 + 80, b1 + 60]], 12);
  await f.up();
  await page.waitForTimeout(400);
  const res1 = await page.evaluate(() => window.vlgloc.view.map.getView().getResolution());
  assert.ok(res1 < res0 * 0.8, `the pinch zoomed in (resolution ${res0} → ${res1})`);
  assert.equal(await page.evaluate(() => window.vlgloc.doc.snapshot()), before, 'no footprint changed');
  assert.equal(await page.evaluate(() => window.vlgloc.undo.canUndo()), false, 'nothing to undo');
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'false');

  // While drawing a polygon: a two-finger pan adds no vertex.
  await page.evaluate(() => window.vlgloc.view.fit());
  await page.getByTestId('tool-polygon').tap();
  await tapMap(page, 0.3, 4.6);
  await sleep(300);
  await tapMap(page, 0.9, 4.6);
  await sleep(300);
  const g = await fingers(page);
  const [c0, c1] = await px(page, 4, 3);
  await g.down([[c0, c1]]);
  await sleep(30);
  await g.down([[c0, c1], [c0 + 100, c1]]);
  await g.move([[c0, c1], [c0 + 100, c1]], [[c0 + 40, c1 + 50], [c0 + 140, c1 + 50]], 8);
  await g.up();
  await sleep(400);
  // Draw's sketch: the two placed vertices and the moving one.
  const sketch = await page.evaluate(() => ({ drawing: window.vlgloc.editor.drawing, coords: window.vlgloc.editor.draw.sketchCoords_?.[0] }));
  assert.ok(sketch.drawing, 'still drawing');
  assert.equal(sketch.coords.length, 3, `the sketch still has its two vertices: ${JSON.stringify(sketch.coords)}`);
  assert.ok(near(sketch.coords[0][0], 0.3) && near(sketch.coords[1][0], 0.9), JSON.stringify(sketch.coords));
  assert.equal(await count(page), 13);
  await page.close();
});

test('selection mode on touch: a finger drag selects a box, taps add and remove, one tap relabels all', T, async () => {
  const map = env.freshMap('touch-multi');
  const page = await env.openEditor(map, { viewport: VIEWPORT });
  await page.getByTestId('tool-multi').tap();
  const [ax, ay] = await px(page, 2.2, 4.6);
  const [bx, by] = await px(page, 8.4, 6.0);
  const f = await fingers(page);
  await f.down([[ax, ay]]);
  await f.move([[ax, ay]], [[bx, by]], 12);
  await f.up();
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length === 2);
  assert.deepEqual((await selectedIds(page)).sort(), ['gondola-3-north', 'gondola-3-south'], 'the box holds gondola 3');
  await tapMap(page, 5.4, 1.7); // add gum
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length === 3);
  await sleep(350);
  await tapMap(page, 5.4, 5.1); // take gondola-3-south out again
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length === 2);
  assert.deepEqual((await selectedIds(page)).sort(), ['gondola-1-south', 'gondola-3-north']);
  assert.equal(await page.evaluate(() => window.vlgloc.doc.isDirty()), false, 'selecting moved nothing');
  await page.getByTestId('sheet-tab-footprint').tap();
  await page.locator('[data-testid=palette-label][data-label="rice ball"]').tap();
  const labels = await page.evaluate(() => ['gondola-1-south', 'gondola-3-north', 'gondola-3-south'].map((id) => window.vlgloc.doc.byId(id).get('props').label));
  assert.deepEqual(labels, ['rice ball', 'rice ball', 'snack']);
  await env.screenshot(page, 'touch-multi-select');
  await page.close();
});

test('a finger places the tracking start: press at the position, drag toward the heading; the map stays, nothing is selected', T, async () => {
  const map = env.freshMap('touch-start');
  const page = await env.openEditor(map, { viewport: VIEWPORT });
  await page.getByTestId('sheet-tab-track').tap();
  await page.waitForSelector('[data-testid=track-source] option[value="drive:retail-walk"]', { state: 'attached' });
  await page.getByTestId('track-start').selectOption('placed');
  await page.waitForFunction(() => document.getElementById('track-start-hint').dataset.placing === 'true');
  const centre = await page.evaluate(() => window.vlgloc.view.map.getView().getCenter());
  // On gondola-1-south (5.4, 1.7), dragged toward −x: placing, not selecting or panning.
  const from = await px(page, 5.4, 1.7);
  const to = await px(page, 4.4, 1.7);
  const f = await fingers(page);
  await f.down([from]);
  await f.move([from], [to]);
  await f.up();
  await page.waitForFunction(() => document.getElementById('track-start-hint').dataset.placing === 'false');
  await sleep(500); // a late click would select now
  assert.deepEqual(await page.evaluate(() => window.vlgloc.view.map.getView().getCenter()), centre, 'the map did not pan');
  assert.deepEqual(await selectedIds(page), [], 'nothing was selected');
  const hint = await page.getByTestId('track-start-hint').textContent();
  const [, x, y, deg] = hint.match(/Start placed at \((-?[\d.]+), (-?[\d.]+)\) m, heading (-?\d+)°/) || [];
  assert.ok(near(Number(x), 5.4, 0.1) && near(Number(y), 1.7, 0.1), hint);
  assert.ok(Math.abs(Math.abs(Number(deg)) - 180) <= 2, hint);
  await page.close();
});
