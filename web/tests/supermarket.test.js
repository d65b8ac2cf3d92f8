// The editor at a supermarket's size (issue 34): 850 footprints with 117 labels over
// 120 m × 84 m (supermarket.js). Labels never print over each other at any zoom (the label
// images drawn on the map canvas are collected and their boxes must not overlap), the
// ablation list and the label palette filter as one types, and the map loads, relabels and
// saves, and pans in measured times (written to test-results/supermarket-metrics.json and
// docs/benchmarks.md; only a generous load bound is asserted).

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startEnv, RESULTS } from './harness.js';
import { LABELS } from './supermarket.js';

let env;
before(async () => {
  env = await startEnv();
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 240_000 };
const metrics = {};
const record = (key, value) => {
  metrics[key] = value;
  fs.mkdirSync(RESULTS, { recursive: true });
  fs.writeFileSync(path.join(RESULTS, 'supermarket-metrics.json'), JSON.stringify(metrics, null, 2) + '\n');
  console.log(`# ${key}: ${JSON.stringify(value)}`);
};

/**
 * Render one frame and return the boxes (device pixels) of every text drawn onto the map's
 * canvases (OpenLayers writes labels with fillText onto the layer canvas, or copies a label
 * drawn off-screen with drawImage): what reaches the screen is measured, not what the layer
 * claims.
 */
function labelBoxes(page) {
  return page.evaluate(() => {
    const proto = CanvasRenderingContext2D.prototype;
    const { drawImage, fillText } = proto;
    const boxes = [];
    const push = (ctx, corners) => {
      const m = ctx.getTransform();
      const pts = corners.map(([x, y]) => [m.a * x + m.c * y + m.e, m.b * x + m.d * y + m.f]);
      const xs = pts.map((p) => p[0]);
      const ys = pts.map((p) => p[1]);
      boxes.push([Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)]);
    };
    proto.fillText = function (text, x, y, ...rest) {
      if (this.canvas.isConnected && String(text).trim()) {
        const t = this.measureText(text);
        const [x0, x1] = [x - t.actualBoundingBoxLeft, x + t.actualBoundingBoxRight];
        const [y0, y1] = [y - t.actualBoundingBoxAscent, y + t.actualBoundingBoxDescent];
        push(this, [[x0, y0], [x1, y0], [x0, y1], [x1, y1]]);
      }
      return fillText.call(this, text, x, y, ...rest);
    };
    proto.drawImage = function (img, ...a) {
      if (img instanceof HTMLCanvasElement && !img.isConnected && this.canvas.isConnected) {
        const [dx, dy, dw, dh] = a.length === 8 ? a.slice(4) : a.length === 4 ? a : [a[0], a[1], img.width, img.height];
        push(this, [[dx, dy], [dx + dw, dy], [dx, dy + dh], [dx + dw, dy + dh]]);
      }
      return drawImage.call(this, img, ...a);
    };
    try {
      window.vlgloc.view.map.renderSync();
    } finally {
      Object.assign(proto, { drawImage, fillText });
    }
    return boxes;
  });
}

/** Pairs of boxes that overlap by more than half a pixel both ways. */
function overlaps(boxes) {
  const sorted = boxes.slice().sort((a, b) => a[0] - b[0]);
  const out = [];
  for (let i = 0; i < sorted.length; i++) {
    for (let j = i + 1; j < sorted.length && sorted[j][0] < sorted[i][2] - 0.5; j++) {
      const [a, b] = [sorted[i], sorted[j]];
      if (Math.min(a[3], b[3]) - Math.max(a[1], b[1]) > 0.5) out.push([a, b]);
    }
  }
  return out;
}

/** Wait for a frame with everything drawn; resolves performance.now() at that moment. */
const drawn = (page) =>
  page.evaluate(
    () =>
      new Promise((resolve) => {
        const map = window.vlgloc.view.map;
        map.once('rendercomplete', () => resolve(performance.now()));
        map.render();
      }),
  );

const percentile = (xs, p) => xs.slice().sort((a, b) => a - b)[Math.min(xs.length - 1, Math.ceil((p / 100) * xs.length) - 1)];
const round = (x) => Math.round(x * 10) / 10;

/** A programmatic pan of `frames` frames, `px` pixels each, as a drag does it; rAF deltas. */
function pan(page, frames = 120, px = 8) {
  return page.evaluate(
    ([frames, px]) =>
      new Promise((resolve) => {
        const view = window.vlgloc.view.map.getView();
        const c0 = view.getCenter();
        const res = view.getResolution();
        view.setHint(1, 1); // ViewHint.INTERACTING, as while a finger or the mouse drags
        const deltas = [];
        let last = null;
        let i = 0;
        const step = (t) => {
          if (last !== null) deltas.push(t - last);
          last = t;
          if (++i > frames) {
            view.setHint(1, -1);
            resolve(deltas);
            return;
          }
          view.setCenter([c0[0] + i * px * res, c0[1] + ((i * px) / 2) * res]);
          requestAnimationFrame(step);
        };
        requestAnimationFrame(step);
      }),
    [frames, px],
  );
}

const frameStats = (deltas) => ({ frames: deltas.length, median_ms: round(percentile(deltas, 50)), p95_ms: round(percentile(deltas, 95)), max_ms: round(Math.max(...deltas)) });

test('a supermarket loads fully drawn in a bounded time; labels never overprint at any zoom; panning is measured', T, async () => {
  const map = env.supermarketMap();
  const page = await env.context.newPage();
  page.on('pageerror', (e) => env.log.push(`[pageerror] ${e.message}\n`));
  await page.goto(`${env.base}/#map=${encodeURIComponent(map)}`);
  await page.waitForFunction((m) => document.body.dataset.map === m && window.vlgloc.featureCount() === 850, map, { timeout: 30_000 });
  const loadMs = await drawn(page);
  record('load_to_drawn_ms', round(loadMs));
  // The goal is 2 s; five times that catches a load gone quadratic without timing noise.
  assert.ok(loadMs < 10_000, `850 footprints drawn ${Math.round(loadMs)} ms after navigation`);
  await env.screenshot(page, 'supermarket-full');

  const view = await page.evaluate(() => {
    const v = window.vlgloc.view.map.getView();
    return { center: v.getCenter(), resolution: v.getResolution(), max: v.getMaxResolution() };
  });
  const shown = {};
  // From the widest zoom out to 1 cm per pixel, in steps of √2.
  for (let r = view.max; r >= 0.01; r /= Math.SQRT2) {
    await page.evaluate((r) => window.vlgloc.view.map.getView().setResolution(r), r);
    const boxes = await labelBoxes(page);
    const bad = overlaps(boxes);
    assert.equal(bad.length, 0, `at ${r.toFixed(3)} m/px ${bad.length} pairs of ${boxes.length} labels overlap, e.g. ${JSON.stringify(bad[0])}`);
    shown[r.toFixed(3)] = boxes.length;
  }
  record('labels_shown_by_resolution_m_per_px', shown);
  await page.evaluate((v) => window.vlgloc.view.map.getView().setResolution(v.resolution), view);
  record('pan_full_view', frameStats(await pan(page)));
  await page.evaluate(() => {
    const v = window.vlgloc.view.map.getView();
    v.setCenter([40, 40]);
    v.setResolution(0.03);
  });
  await drawn(page);
  await env.screenshot(page, 'supermarket-zoomed');
  // Zoomed in to aisle level most footprints in view carry their label.
  const zoomed = await labelBoxes(page);
  assert.equal(overlaps(zoomed).length, 0);
  const inView = await page.evaluate(() => {
    const map = window.vlgloc.view.map;
    return window.vlgloc.doc.source.getFeaturesInExtent(map.getView().calculateExtent(map.getSize())).length;
  });
  record('labels_zoomed_0.03', { shown: zoomed.length, footprints_in_view: inView });
  assert.ok(zoomed.length >= inView / 2, `${zoomed.length} labels for ${inView} footprints in view`);
  record('pan_zoomed_0.03', frameStats(await pan(page)));
  await page.close();
});

test('the demo store still shows every label at its default view, none overprinting', T, async () => {
  const map = env.freshMap('demo-labels');
  const page = await env.openEditor(map);
  // The same measurements on the demo store (13 footprints): what the machine gives anyway.
  record('demo_load_to_drawn_ms', round(await drawn(page)));
  const boxes = await labelBoxes(page);
  const count = await page.evaluate(() => window.vlgloc.featureCount());
  assert.equal(overlaps(boxes).length, 0);
  assert.equal(boxes.length, count, `${boxes.length} of ${count} labels shown`);
  await env.screenshot(page, 'demo-store-labels');
  record('pan_demo', frameStats(await pan(page)));
  await page.close();
});

test('the ablation list and the label palette filter as one types; relabel + save is measured', T, async () => {
  const map = env.supermarketMap();
  const page = await env.openEditor(map);
  const visible = (testid) => page.locator(`[data-testid=${testid}]:visible`).count();

  // The ablation list: 117 labels, narrowed by the search; a tick survives the filter.
  assert.equal(await page.locator('[data-testid=exclude-checkbox]').count(), LABELS.length);
  await page.getByTestId('loc-exclude-search').fill('frozen');
  assert.equal(await visible('exclude-checkbox'), LABELS.filter((l) => l.includes('frozen')).length);
  await page.locator('[data-testid=exclude-checkbox][data-label="frozen tea"]').check();
  await page.getByTestId('loc-exclude-search').fill('FROZEN T');
  assert.equal(await visible('exclude-checkbox'), 1, 'case-insensitive');
  await page.getByTestId('loc-exclude-search').fill('no such label');
  assert.equal(await visible('exclude-checkbox'), 0);
  assert.equal(await page.getByTestId('loc-exclude-empty').isVisible(), true);
  await page.getByTestId('loc-exclude-search').fill('');
  assert.equal(await visible('exclude-checkbox'), LABELS.length);
  assert.equal(await page.locator('[data-testid=exclude-checkbox]:checked').count(), 1);
  assert.equal(await page.locator('#loc-exclude-count').textContent(), '(1 excluded)');

  // The palette: select a footprint, type to find its new label, tap it.
  await page.evaluate(() => window.vlgloc.editor.select(window.vlgloc.doc.byId('g10-2-1-south')));
  await page.getByTestId('palette-search').waitFor();
  assert.equal(await visible('palette-label'), LABELS.length);
  await page.getByTestId('palette-search').fill('tea');
  assert.equal(await visible('palette-label'), LABELS.filter((l) => l.includes('tea')).length);
  await page.getByTestId('palette-search').fill('dried t');
  assert.deepEqual(await page.locator('[data-testid=palette-label]:visible').evaluateAll((bs) => bs.map((b) => b.dataset.label)), ['dried tea']);
  await env.screenshot(page, 'supermarket-palette');

  const timing = await page.evaluate(async () => {
    const t0 = performance.now();
    document.querySelector('[data-testid=palette-label][data-label="dried tea"]').click();
    const relabelled = performance.now();
    const saved = await window.vlgloc.mapDocument.save();
    const savedAt = performance.now();
    await new Promise((resolve) => {
      const map = window.vlgloc.view.map;
      map.once('rendercomplete', resolve);
      map.render();
    });
    return { saved, relabel_ms: relabelled - t0, save_ms: savedAt - relabelled, total_ms: performance.now() - t0 };
  });
  assert.equal(timing.saved, true);
  record('relabel_and_save', { relabel_ms: round(timing.relabel_ms), save_ms: round(timing.save_ms), total_ms: round(timing.total_ms) });
  const onDisk = env.readFootprints(map).features.find((f) => f.properties.id === 'g10-2-1-south');
  assert.equal(onDisk.properties.label, 'dried tea');
  // Enter takes the one match left.
  await page.getByTestId('palette-search').fill('organic fr');
  await page.getByTestId('palette-search').press('Enter');
  assert.equal(await page.evaluate(() => window.vlgloc.doc.byId('g10-2-1-south').get('props').label), 'organic fruit');
  await page.close();
});
