// Localize-panel tests in headless Chromium against a real `vlgloc serve` on a copy of the
// demo store: a demo frame, the label-exclusion ablation, and the multipart image upload.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startEnv } from './harness.js';

let env;
before(async () => {
  env = await startEnv();
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 180_000 };

const chipTexts = (page, testid) => page.locator(`[data-testid="${testid}"] .chip`).allTextContents();

function frameDetections(map, frame) {
  return JSON.parse(fs.readFileSync(path.join(env.mapsDir, map, 'frames', frame, 'detections.json'), 'utf8')).cameras;
}

async function pickFrame(page, frame) {
  await page.waitForSelector(`[data-testid=loc-frame] option[value="${frame}"]`, { state: 'attached' });
  await page.getByTestId('loc-frame').selectOption(frame);
  await page.getByTestId('loc-hypotheses').selectOption('200000');
}

async function run(page) {
  const request = page.waitForRequest((r) => r.url().endsWith('/localize') && r.method() === 'POST');
  const response = page.waitForResponse((r) => r.url().endsWith('/localize'));
  await page.getByTestId('loc-run').click();
  const [req, res] = await Promise.all([request, response]);
  await page.waitForSelector('[data-testid=loc-busy]', { state: 'hidden' });
  return { req, res };
}

test('localize a demo frame: heatmap, estimate, rays and the per-camera panel', T, async () => {
  const map = env.freshMap('loc');
  const page = await env.openEditor(map);
  await pickFrame(page, 'frame-01');
  const { req, res } = await run(page);
  assert.equal(res.status(), 200, await res.text());
  const body = req.postDataJSON();
  assert.equal(body.hypotheses, 200000);
  assert.deepEqual(body.detections.cameras, frameDetections(map, 'frame-01'), 'replay sends the recorded detections');
  assert.ok(body.scan && Array.isArray(body.scan.ranges), 'the frame’s scan is sent');
  assert.equal(body.mode, undefined, 'auto mode lets the server choose');
  assert.equal(body.ground_truth.length, 3);
  const result = await res.json();

  await page.getByTestId('loc-result').waitFor({ state: 'visible' });
  // Estimate shown, numerically the server's.
  const est = page.getByTestId('loc-estimate');
  assert.match(await est.textContent(), /estimate\s+x [0-9.]+ m, y [0-9.]+ m, θ -?[0-9.]+°/);
  assert.ok(Math.abs(Number(await est.getAttribute('data-x')) - result.x) < 1e-9);
  assert.match(await page.getByTestId('loc-ground-truth').textContent(), /error/);

  // Per camera: recognized labels as the frame recorded them, and what the map predicts.
  const detections = frameDetections(map, 'frame-01');
  for (let i = 0; i < 3; i++) {
    assert.deepEqual((await chipTexts(page, `camera-${i}-recognized`)).sort(), [...detections[i]].sort(), `camera ${i} recognized`);
    assert.deepEqual(await chipTexts(page, `camera-${i}-predicted`), result.cameras[i].predicted_at_estimate, `camera ${i} predicted`);
    const thumb = page.getByTestId(`camera-${i}-thumb`);
    assert.equal(await thumb.evaluate((n) => n.tagName), 'IMG', 'the demo frames carry rendered camera images');
    assert.match(await thumb.getAttribute('src'), /\/frames\/frame-01\/files\/.+\.jpg$/);
  }
  // frame-01's front camera reports `snack` while it faces the `gum` side: flagged.
  assert.equal(await page.getByTestId('camera-0').getAttribute('data-wrong'), 'true');
  assert.match(await page.getByTestId('camera-0-verdict').textContent(), /snack/);
  assert.equal(await page.locator('[data-testid=camera-0-recognized] .chip.bad').textContent(), 'snack');

  // The heatmap overlay and the rays are on the map.
  const overlay = await page.evaluate(() => {
    const v = window.vlgloc.view;
    const feats = v.resultSource.getFeatures();
    return {
      heatmap: v.heatmapLayer.getVisible() && !!v.heatmapLayer.getSource(),
      extent: v.heatmapLayer.getSource()?.getImageExtent(),
      rays: feats.filter((f) => f.get('kind') === 'ray').map((f) => f.get('status')),
      estimate: feats.some((f) => f.get('kind') === 'estimate'),
      truth: feats.some((f) => f.get('kind') === 'ground_truth'),
    };
  });
  assert.ok(overlay.heatmap, 'heatmap layer shown');
  assert.deepEqual(overlay.extent, result.heatmap.extent);
  assert.equal(overlay.rays.length, result.rays.estimate.length);
  assert.ok(overlay.rays.includes('match'), 'some rays hit recognized labels');
  assert.ok(overlay.estimate && overlay.truth, 'estimate and ground-truth arrows');
  await page.getByTestId('loc-opacity').fill('0.35');
  assert.equal(await page.evaluate(() => window.vlgloc.view.heatmapLayer.getOpacity()), 0.35);
  await page.getByTestId('loc-opacity').fill('0.6');
  await page.waitForTimeout(300);
  await env.screenshot(page, 'localize-frame-01');
  await page.close();
});

test('exclude a label and rerun: the request excludes it and both heatmaps are compared', T, async () => {
  const map = env.freshMap('ablation');
  const page = await env.openEditor(map);
  await pickFrame(page, 'frame-02');
  await page.getByTestId('loc-mode').selectOption('vision');
  const first = await run(page);
  assert.equal(first.res.status(), 200);
  assert.equal(first.req.postDataJSON().exclude_labels, undefined);
  assert.equal(await page.getByTestId('loc-compare').isVisible(), false, 'one run: nothing to compare yet');

  await page.locator('[data-testid=exclude-checkbox][data-label="snack"]').check();
  const second = await run(page);
  assert.equal(second.res.status(), 200, await second.res.text());
  const sent = second.req.postDataJSON();
  assert.deepEqual(sent.exclude_labels, ['snack'], 'the request excludes snack');
  assert.equal(sent.mode, 'vision');
  const answer = await second.res.json();
  assert.deepEqual(answer.exclude_labels, ['snack']);

  await page.getByTestId('loc-compare').waitFor({ state: 'visible' });
  await page.waitForFunction(() =>
    ['heatmap-previous', 'heatmap-current'].every((t) => document.querySelector(`[data-testid=${t}]`)?.dataset.heatmap === 'drawn'),
  );
  assert.equal(await page.getByTestId('compare-previous').getAttribute('data-excluded'), '');
  assert.equal(await page.getByTestId('compare-current').getAttribute('data-excluded'), 'snack');
  assert.match(await page.getByTestId('compare-current').textContent(), /without snack/);
  assert.match(await page.getByTestId('compare-previous').textContent(), /all labels/);
  assert.match(await page.getByTestId('loc-excluded').textContent(), /snack/);
  // The front camera recognized snack in frame-02: it is now listed as excluded.
  const frontDet = frameDetections(map, 'frame-02')[0];
  if (frontDet.includes('snack')) assert.deepEqual(await chipTexts(page, 'camera-0-excluded'), ['snack']);
  // Both canvases really hold heatmap pixels (not blank).
  const inked = await page.evaluate(() =>
    ['heatmap-previous', 'heatmap-current'].map((t) => {
      const c = document.querySelector(`[data-testid=${t}]`);
      const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      const colours = new Set();
      for (let i = 0; i < d.length; i += 4 * 37) colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
      return colours.size;
    }),
  );
  assert.ok(inked.every((n) => n > 20), `canvases have heatmap colours: ${inked}`);

  // Clicking the previous card shows it on the main map.
  await page.getByTestId('compare-previous').click();
  await page.waitForSelector('[data-testid=compare-previous].shown');
  assert.match(await page.getByTestId('map-legend').textContent(), /previous run/);
  await page.getByTestId('compare-current').click();
  await page.waitForTimeout(300);
  await env.screenshot(page, 'localize-ablation-compare');
  await page.close();
});

test('pasted detections with a name the map lacks: shown as unmatched, scan-less vision run', T, async () => {
  const map = env.freshMap('unmatched');
  const page = await env.openEditor(map);
  await page.getByTestId('loc-hypotheses').selectOption('200000');
  await page.locator('#loc-detections-box summary').click();
  await page.getByTestId('loc-detections').fill(JSON.stringify({ cameras: [['drink', 'magazine'], ['register'], []] }));
  const { req, res } = await run(page);
  assert.equal(res.status(), 200, await res.text());
  const body = req.postDataJSON();
  assert.equal(body.scan, undefined, 'no frame: no scan');
  assert.equal(body.ground_truth, undefined, 'no frame: no ground truth');
  assert.deepEqual(await chipTexts(page, 'camera-0-recognized'), ['drink']);
  assert.deepEqual(await chipTexts(page, 'camera-0-unmatched'), ['magazine']);
  assert.deepEqual(await chipTexts(page, 'camera-2-recognized'), []);
  assert.equal(await page.getByTestId('loc-ground-truth').count(), 0);
  assert.match(await page.getByTestId('loc-summary').textContent(), /mode vision/);
  await page.close();
});

test('upload three camera images: the OCR recognizer runs on the server, replay works', T, async () => {
  const map = env.freshMap('upload');
  const page = await env.openEditor(map);
  // Three small real PNGs: the map's occupancy image serves as a stand-in camera image.
  const png = Buffer.from(await (await fetch(`${env.base}/api/maps/${map}/occupancy.png`)).arrayBuffer());
  const dir = fs.mkdtempSync(path.join(env.tmp, 'images-'));
  const files = ['cam0.png', 'cam1.png', 'cam2.png'].map((n) => {
    fs.writeFileSync(path.join(dir, n), png);
    return path.join(dir, n);
  });
  await page.getByTestId('loc-image-0').setInputFiles(files);
  await page.waitForFunction(() => document.getElementById('loc-drop').dataset.images === '3');
  // Dropping one image on a slot replaces that camera's image.
  await page.evaluate(async (b64) => {
    const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const dt = new DataTransfer();
    dt.items.add(new File([bytes], 'left-replaced.png', { type: 'image/png' }));
    const slot = document.querySelector('[data-testid=loc-slot-1]');
    slot.dispatchEvent(new DragEvent('dragover', { dataTransfer: dt, bubbles: true, cancelable: true }));
    slot.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, png.toString('base64'));
  await page.waitForFunction(() => document.querySelector('[data-testid=loc-slot-1] .slot-file').textContent === 'left-replaced.png');
  assert.equal(await page.locator('[data-testid=loc-slot-0] .slot-file').textContent(), 'cam0.png');
  await page.getByTestId('loc-hypotheses').selectOption('200000');

  // The server's offline recognizer (OCR) reads the uploaded images: the request names it.
  await page.getByTestId('loc-recognizer').selectOption('ocr');
  const first = await run(page);
  assert.match(first.req.headers()['content-type'], /^multipart\/form-data/);
  assert.equal(first.res.status(), 200, await first.res.text());
  const answer = await first.res.json();
  assert.equal(answer.cameras.length, 3);
  const err = page.getByTestId('loc-error');
  assert.equal(await err.isVisible(), false);
  await env.screenshot(page, 'localize-upload-ocr');

  // Replay with a frame's recorded detections: the same upload succeeds, thumbnails shown.
  await page.getByTestId('loc-frame').selectOption('frame-02');
  await page.getByTestId('loc-recognizer').selectOption('replay');
  // Record the multipart parts the page sends (the browser does not expose file bodies).
  await page.evaluate(() => {
    const orig = window.fetch;
    window.fetch = (url, init) => {
      if (init?.body instanceof FormData) window.__parts = [...init.body.keys()];
      return orig(url, init);
    };
  });
  const second = await run(page);
  assert.equal(second.res.status(), 200, await second.res.text());
  assert.match(second.req.headers()['content-type'], /^multipart\/form-data/);
  const parts = await page.evaluate(() => window.__parts);
  assert.deepEqual(parts.sort(), ['detections', 'image0', 'image1', 'image2', 'options', 'scan']);
  assert.equal(await err.isVisible(), false);
  for (let i = 0; i < 3; i++) {
    const thumb = page.getByTestId(`camera-${i}-thumb`);
    assert.equal(await thumb.evaluate((n) => n.tagName), 'IMG');
    assert.match(await thumb.getAttribute('src'), /^blob:/);
  }
  await env.screenshot(page, 'localize-upload-replay');
  await page.close();
});

test('the answer a robot acts on: refined pose, 3-σ ellipse, modes, and the ambiguity warning', T, async () => {
  const map = env.freshMap('uncertainty');
  const page = await env.openEditor(map);
  await pickFrame(page, 'frame-01');
  const { req, res } = await run(page);
  assert.equal(res.status(), 200, await res.text());
  assert.equal(req.postDataJSON().refine, undefined, 'refinement on by default');
  const result = await res.json();
  assert.equal(result.mode, 'fused');
  assert.equal(result.refined, true);
  assert.equal(await page.getByTestId('loc-estimate').getAttribute('data-refined'), 'true');
  assert.ok(Math.abs(Number(await page.getByTestId('loc-estimate').getAttribute('data-x')) - result.x) < 1e-9, 'the estimate shown is the refined answer');
  assert.match(await page.getByTestId('loc-global').textContent(), /global step\s+x [0-9.]+ m/);
  const sx = Math.sqrt(result.covariance[0][0]);
  assert.ok(Math.abs(Number(await page.getByTestId('loc-uncertainty').getAttribute('data-sx')) - sx) < 1e-12);
  assert.match(await page.getByTestId('loc-modes').textContent(), /mode/);

  // On the map: the ellipse (the server's semi-axes, around the refined pose), one ring per
  // mode when there are several, and the global step's pose.
  const drawn = await page.evaluate(() => {
    const feats = window.vlgloc.view.resultSource.getFeatures();
    const e = feats.find((f) => f.get('kind') === 'uncertainty');
    const ring = e?.getGeometry().getCoordinates()[0];
    return {
      ellipse: e ? { a: e.get('semi_major_m'), b: e.get('semi_minor_m'), ambiguous: e.get('ambiguous'), first: ring[0], n: ring.length } : null,
      modes: feats
        .filter((f) => f.get('kind') === 'mode')
        .sort((a, b) => a.get('index') - b.get('index'))
        .map((f) => ({ share: f.get('share'), chosen: f.get('chosen') })),
      global: feats.some((f) => f.get('kind') === 'global'),
    };
  });
  assert.ok(drawn.ellipse, 'the uncertainty ellipse is drawn');
  assert.equal(drawn.ellipse.a, result.ellipse.semi_major_m);
  assert.equal(drawn.ellipse.b, result.ellipse.semi_minor_m);
  assert.equal(drawn.ellipse.ambiguous, result.ambiguous);
  const c = Math.cos(result.ellipse.angle_rad);
  const s = Math.sin(result.ellipse.angle_rad);
  assert.ok(Math.hypot(drawn.ellipse.first[0] - (result.x + c * result.ellipse.semi_major_m), drawn.ellipse.first[1] - (result.y + s * result.ellipse.semi_major_m)) < 1e-9);
  if (result.modes.length > 1) {
    assert.deepEqual(drawn.modes, result.modes.map((m) => ({ share: m.share, chosen: m.chosen })));
  }
  assert.ok(drawn.global, 'the global step is marked');
  assert.match(await page.getByTestId('map-legend').textContent(), /uncertainty ellipse/);
  assert.equal(await page.getByTestId('loc-ambiguous').count(), result.ambiguous ? 1 : 0);
  await env.screenshot(page, 'localize-uncertainty');

  // The whole map's basins: asked for, said in the answer and the panel.
  assert.equal(req.postDataJSON().search, undefined, 'the sampled search by default');
  assert.equal(result.search, 'sampled');
  for (const search of ['basins', 'branch-and-bound']) {
    await page.getByTestId('loc-search').selectOption(search);
    const other = await run(page);
    assert.equal(other.req.postDataJSON().search, search);
    const answer = await other.res.json();
    assert.equal(answer.search, search);
    assert.ok(answer.mode_count >= result.mode_count);
    assert.equal(await page.getByTestId('loc-modes').getAttribute('data-search'), search);
    assert.match(await page.getByTestId('loc-modes').textContent(), new RegExp(`over the whole map \\(search: ${search}\\)`));
    if (search === 'branch-and-bound') assert.ok(answer.branch_bound.roots > 0, 'the search says what it did');
  }
  await page.getByTestId('loc-search').selectOption('sampled');

  // Refinement off: the paper's sampled answer, no global marker.
  await page.getByTestId('loc-refine').uncheck();
  const second = await run(page);
  assert.equal(second.req.postDataJSON().refine, false);
  const unrefined = await second.res.json();
  assert.equal(unrefined.refined, false);
  assert.deepEqual({ x: unrefined.x, y: unrefined.y, theta: unrefined.theta }, result.global);
  assert.equal(await page.getByTestId('loc-global').count(), 0);
  await page.close();
});

test('an observation with no usable label: the warning and the ambiguity are shown', T, async () => {
  const map = env.freshMap('nolabel');
  const page = await env.openEditor(map);
  await page.getByTestId('loc-hypotheses').selectOption('50000');
  await page.locator('#loc-detections-box summary').click();
  await page.getByTestId('loc-detections').fill(JSON.stringify({ cameras: [['magazine'], [], []] }));
  const { res } = await run(page);
  assert.equal(res.status(), 200, await res.text());
  const result = await res.json();
  assert.equal(result.ambiguous, true);
  assert.equal(result.warnings.length, 1);
  await page.getByTestId('loc-ambiguous').waitFor({ state: 'visible' });
  assert.match(await page.getByTestId('loc-warning').textContent(), /no usable label/);
  const ellipse = await page.evaluate(() => window.vlgloc.view.resultSource.getFeatures().find((f) => f.get('kind') === 'uncertainty')?.get('ambiguous'));
  assert.equal(ellipse, true, 'the ellipse is drawn as ambiguous');
  await page.close();
});

test('extents: a band per label on each thumbnail, extent rays on the map, hover picks them out', T, async () => {
  const map = env.freshMap('extents');
  const page = await env.openEditor(map);
  await pickFrame(page, 'frame-02');
  await page.getByTestId('loc-mode').selectOption('vision');
  // frame-02's labels, each placed in the image: camera i's j-th label at [0.2 + 0.25j, 0.6 + 0.25j].
  const cameras = frameDetections(map, 'frame-02').map((labels) =>
    labels.map((label, j) => ({ label, extent: [Math.min(0.2 + 0.25 * j, 0.9), Math.min(0.6 + 0.25 * j, 1)] })),
  );
  await page.locator('#loc-detections-box summary').click();
  await page.getByTestId('loc-detections').fill(JSON.stringify({ cameras }));
  const { req, res } = await run(page);
  assert.equal(res.status(), 200, await res.text());
  assert.deepEqual(req.postDataJSON().detections.cameras, cameras, 'the extents are sent as given');
  assert.equal(req.postDataJSON().extent, undefined, 'extents are used by default');
  const answer = await res.json();
  assert.ok(answer.extents, 'the answer reports the extents');
  assert.match(await page.getByTestId('loc-extents').textContent(), /S \+ E\/D max/);

  // Each reported extent is a band over its camera's thumbnail, where the camera saw it.
  for (let i = 0; i < 3; i++) {
    const reported = answer.extents.reported[i];
    const bands = page.getByTestId(`camera-${i}-extent`);
    assert.equal(await bands.count(), reported.length, `camera ${i}: one band per extent`);
    for (let k = 0; k < reported.length; k++) {
      const b = bands.nth(k);
      assert.equal(await b.getAttribute('data-label'), reported[k].label);
      assert.equal(Number(await b.getAttribute('data-u0')), reported[k].extent[0]);
      const box = await b.boundingBox();
      const thumb = await page.getByTestId(`camera-${i}-thumb`).boundingBox();
      const left = (box.x - thumb.x) / thumb.width;
      assert.ok(Math.abs(left - reported[k].extent[0]) < 0.01, `camera ${i} band ${k} at ${left}`);
    }
  }

  // The map shows the extent rays at the estimate, coloured by agreement.
  assert.equal(await page.getByTestId('loc-rays').inputValue(), 'extents_estimate');
  const rays = await page.evaluate(() =>
    window.vlgloc.view.resultSource
      .getFeatures()
      .filter((f) => f.get('kind') === 'extent-ray')
      .map((f) => f.get('status')),
  );
  assert.equal(rays.length, answer.extents.rays_at_estimate.length);
  assert.ok(rays.every((s) => ['agree', 'contradict', 'silent'].includes(s)));
  assert.match(await page.getByTestId('map-legend').textContent(), /where the camera saw it/);

  // Hovering a band picks out the rays that fall in that label's extent.
  const label = answer.extents.reported[0][0].label;
  const expected = answer.extents.rays_at_estimate.filter((r) => r.camera === 0 && r.expected.includes(label)).length;
  assert.ok(expected > 0, 'some rays fall in the extent');
  await page.getByTestId('camera-0-extent').first().hover();
  const lit = await page.evaluate(() => window.vlgloc.view.resultSource.getFeatures().filter((f) => f.get('highlighted')).length);
  assert.equal(lit, expected);
  await env.screenshot(page, 'localize-extents');
  await page.mouse.move(0, 0);

  // Switched off: the labels alone, as in the paper; no bands, the usual rays.
  await page.getByTestId('loc-use-extents').uncheck();
  const off = await run(page);
  assert.deepEqual(off.req.postDataJSON().extent, { enabled: false });
  const plain = await off.res.json();
  assert.equal(plain.extents, null);
  assert.equal(await page.getByTestId('camera-0-extent').count(), 0);
  assert.equal(await page.getByTestId('loc-rays').inputValue(), 'estimate');
  await page.close();
});
