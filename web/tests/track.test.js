// Track-panel tests in headless Chromium against a real `vlgloc serve` on a copy of the
// demo store: replay the bundled drive (retail-walk) as a tracking session — particles over
// the map, the trails growing, the error falling under a bound, Pause stopping, Reset
// deleting the session — and the sample frames in order (no odometry: warnings shown).

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startEnv, mapPixel } from './harness.js';

let env;
before(async () => {
  env = await startEnv();
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 180_000 };

const layerCounts = (page) =>
  page.evaluate(() => {
    const v = window.vlgloc.view;
    const kinds = {};
    for (const f of v.trackSource.getFeatures()) kinds[f.get('kind')] = (kinds[f.get('kind')] || 0) + 1;
    const trail = v.trackSource.getFeatures().find((f) => f.get('kind') === 'estimate-trail');
    const truth = v.trackSource.getFeatures().find((f) => f.get('kind') === 'truth-trail');
    return {
      particles: v.particleSource.getFeatures().length,
      kinds,
      trail: trail ? trail.getGeometry().getCoordinates().length : 0,
      truth: truth ? truth.getGeometry().getCoordinates().length : 0,
    };
  });

const status = (page) =>
  page.evaluate(() => {
    const s = document.getElementById('track-status');
    return { frame: Number(s.dataset.frame), frames: Number(s.dataset.frames), error: s.dataset.error === undefined ? null : Number(s.dataset.error), converged: s.dataset.converged, playing: s.dataset.playing, text: s.textContent };
  });

/** Step once on a new session: what was asked and answered (201), the first frame drawn. */
async function stepNewSession(page) {
  const created = page.waitForResponse((r) => r.url().endsWith('/sessions') && r.request().method() === 'POST');
  await page.getByTestId('track-step').click();
  const res = await created;
  assert.equal(res.status(), 201);
  await page.waitForFunction(() => Number(document.getElementById('track-status').dataset.frame) === 1);
  return { asked: res.request().postDataJSON(), answer: await res.json() };
}

async function openTrack(page) {
  await page.waitForSelector('[data-testid=track-source] option[value="drive:retail-walk"]', { state: 'attached' });
  await page.waitForFunction(() => Number(document.getElementById('track-status').dataset.frames) === 40);
  await page.getByTestId('track-particles').selectOption('20000');
}

test('replay the demo drive: step, play, pause; particles, trails, ellipse, error under a bound', T, async () => {
  const map = env.freshMap('track');
  const page = await env.openEditor(map);
  await openTrack(page);
  assert.equal(await page.getByTestId('track-method').inputValue(), 'vs');

  // Every frame carries its index in the session (`seq`), so a repeated request is
  // answered again, not applied twice.
  const seqs = [];
  page.on('request', (r) => {
    if (r.url().endsWith('/frames') && r.method() === 'POST') seqs.push(r.postDataJSON().seq);
  });
  // Step: the session is created, the first frame answered and drawn.
  const created = page.waitForResponse((r) => r.url().endsWith('/sessions') && r.request().method() === 'POST');
  await page.getByTestId('track-step').click();
  const res = await created;
  assert.equal(res.status(), 201);
  // The session models the drive's own odometry noise (the simulator's σ's at 3 σ), not
  // nav2's defaults, and the status line says which.
  const asked = res.request().postDataJSON();
  assert.equal(asked.motion_noise?.trans_from_trans, 0.0081, JSON.stringify(asked));
  assert.deepEqual((await res.json()).motion_noise, asked.motion_noise);
  await page.waitForFunction(() => Number(document.getElementById('track-status').dataset.frame) === 1);
  assert.match(await page.locator('#track-noise').textContent(), /odometry noise α1–α4 0\.0081, 0\.0009, 0\.0081, 0 \(the drive's\)/);
  let c = await layerCounts(page);
  assert.ok(c.particles > 100 && c.particles <= 1000, `particles drawn: ${c.particles}`);
  assert.ok(c.kinds.uncertainty === 1, `the 3-σ ellipse is drawn: ${JSON.stringify(c.kinds)}`);
  assert.ok(c.kinds.estimate > 0 && c.kinds.ground_truth > 0, JSON.stringify(c.kinds));
  const id = await page.getByTestId('track-panel').getAttribute('data-session');
  assert.match(id, /^[0-9a-f]{32}$/);

  // Play to frame ≥ 12, then pause: stepping stops.
  await page.getByTestId('track-play').click();
  await page.waitForFunction(() => Number(document.getElementById('track-status').dataset.frame) >= 12, null, { timeout: 90_000 });
  await page.getByTestId('track-pause').click();
  await page.waitForFunction(() => document.getElementById('track-status').dataset.playing === 'false');
  await page.waitForTimeout(300); // a frame in flight when Pause was pressed lands
  const paused = (await status(page)).frame;
  await page.waitForTimeout(1500);
  assert.equal((await status(page)).frame, paused, 'no frame is sent while paused');
  c = await layerCounts(page);
  assert.equal(c.trail, paused, 'the estimate trail has a point per frame');
  assert.equal(c.truth, paused, 'the ground-truth trail too');
  const s = await status(page);
  assert.match(s.text, new RegExp(`frame ${paused}/40`));
  assert.match(s.text, /particles/);
  assert.ok(s.error !== null && s.error < 0.5, `error after ${paused} frames: ${s.error} m (${s.text})`);
  assert.deepEqual(seqs, [...Array(paused).keys()], 'seq counts the frames from 0');
  assert.match(await page.locator('#track-converged').textContent(), /converged/);
  await env.screenshot(page, 'track-drive');

  // Step once more by hand.
  await page.getByTestId('track-step').click();
  await page.waitForFunction((n) => Number(document.getElementById('track-status').dataset.frame) === n + 1, paused);

  // Reset deletes the session on the server and clears the drawing.
  const deleted = page.waitForResponse((r) => r.request().method() === 'DELETE' && r.url().includes(`/sessions/${id}`));
  await page.getByTestId('track-reset').click();
  assert.equal((await deleted).status(), 204);
  c = await layerCounts(page);
  assert.equal(c.particles, 0);
  assert.equal(c.trail, 0);
  const gone = await env.api('GET', `/api/maps/${map}/sessions/${id}`);
  assert.equal(gone.status, 404);
  assert.equal((await status(page)).frame, 0);
  await page.close();
});

test('vision alone is weighed by the camera model unless the paper\'s score is chosen; the status line says which', T, async () => {
  const map = env.freshMap('track-vision');
  const page = await env.openEditor(map);
  await openTrack(page);
  const session = async () => ({
    ...(await stepNewSession(page)),
    used: (await page.locator('#track-vision-used').count()) ? await page.locator('#track-vision-used').textContent() : null,
  });
  // vo with the method's default: the server picks the camera model and says so.
  await page.getByTestId('track-method').selectOption('vo');
  let s = await session();
  assert.equal(s.asked.vision_likelihood, undefined, JSON.stringify(s.asked));
  assert.equal(s.answer.vision_likelihood, 'detection');
  assert.equal(s.answer.detection_temperature, 3);
  assert.equal(s.used, ' · vision: camera model (detection, log L ÷ 3)');
  await page.getByTestId('track-status').scrollIntoViewIfNeeded();
  await env.screenshot(page, 'track-vision');
  // The paper's score, asked for: a new session weighed by S.
  await page.getByTestId('track-vision').selectOption('score');
  await page.waitForFunction(() => Number(document.getElementById('track-status').dataset.frame) === 0);
  s = await session();
  assert.equal(s.asked.vision_likelihood, 'score');
  assert.equal(s.answer.vision_likelihood, 'score');
  assert.equal(s.answer.detection_temperature, null);
  assert.equal(s.used, " · vision: the paper's score S");
  // The scan alone has no vision term: the choice is disabled and the status line silent.
  await page.getByTestId('track-method').selectOption('mcl');
  assert.equal(await page.getByTestId('track-vision').isDisabled(), true);
  s = await session();
  assert.equal(s.asked.vision_likelihood, undefined, 'a disabled choice is not sent');
  assert.equal(s.answer.vision_likelihood, null);
  assert.equal(s.used, null);
  await page.close();
});

test('a lost filter says it injects global hypotheses, and how it drew them', T, async () => {
  const map = env.freshMap('track-lost');
  const page = await env.openEditor(map);
  await openTrack(page);
  // The demo drive is never lost; the server's real answer to the second frame is marked
  // as a lost filter's, as a kidnapped robot's would be.
  let n = 0;
  await page.route('**/sessions/*/frames', async (route) => {
    const res = await route.fetch();
    const body = await res.json();
    n += 1;
    if (n === 2) Object.assign(body, { injected: 1234, proposals: 100000 });
    await route.fulfill({ response: res, json: body });
  });
  for (let i = 1; i <= 3; i++) {
    await page.getByTestId('track-step').click();
    await page.waitForFunction((k) => Number(document.getElementById('track-status').dataset.frame) === k, i);
    const lost = page.locator('#track-injected');
    if (i === 2) {
      assert.equal(await lost.textContent(), " · lost: 1,234 global hypotheses injected, drawn by this frame's likelihood from 100,000");
      assert.equal(await lost.getAttribute('class'), 'warn');
    } else {
      assert.equal(await lost.count(), 0, `frame ${i} was not lost`);
    }
  }
  await page.close();
});

test('replay the sample frames in order: no odometry, warnings shown, nothing crashes', T, async () => {
  const map = env.freshMap('track-frames');
  const page = await env.openEditor(map);
  await openTrack(page);
  await page.getByTestId('track-source').selectOption('frames');
  await page.waitForFunction(() => Number(document.getElementById('track-status').dataset.frames) >= 5);
  for (let i = 1; i <= 2; i++) {
    await page.getByTestId('track-step').click();
    await page.waitForFunction((n) => Number(document.getElementById('track-status').dataset.frame) === n, i);
  }
  const warnings = await page.locator('[data-testid=track-warnings] li').allTextContents();
  assert.ok(warnings.some((w) => /no odometry/.test(w)), `warnings: ${warnings}`);
  assert.equal(await page.getByTestId('track-error').isVisible(), false);
  await page.close();
});

test("the filter starts anywhere, at the first frame's ground truth, or at a pose placed on the map by press and drag", T, async () => {
  const map = env.freshMap('track-start');
  const page = await env.openEditor(map);
  await openTrack(page);
  await page.getByTestId('track-method').selectOption('vo');
  const drive = (await env.api('GET', `/api/maps/${map}/drives/retail-walk`)).data;
  const truth = drive.frames[0].ground_truth;
  const nav2 = [0.25, 0, 0, 0, 0.25, 0, 0, 0, (Math.PI / 12) ** 2];
  // How far the drawn particles lie from a point, at most.
  const spread = (p) => page.evaluate(([x, y]) => Math.max(...window.vlgloc.view.particleSource.getFeatures().map((f) => Math.hypot(f.getGeometry().getCoordinates()[0] - x, f.getGeometry().getCoordinates()[1] - y))), [p.x, p.y]);
  const firstFrame = async () => ({ ...(await stepNewSession(page)), spread });

  // Anywhere: no start is sent, the particles cover the store.
  let s = await firstFrame();
  assert.equal(s.asked.start, undefined);
  assert.equal(s.answer.start, null);
  assert.ok((await s.spread(truth)) > 5, 'a global start spreads over the store');

  // At the first frame's ground truth, with nav2's initial covariance: the particles stay near it.
  await page.getByTestId('track-start').selectOption('truth');
  await page.waitForFunction(() => Number(document.getElementById('track-status').dataset.frame) === 0);
  s = await firstFrame();
  assert.deepEqual(s.asked.start, { pose: { x: truth.x, y: truth.y, theta: truth.theta } });
  assert.deepEqual(s.answer.start.pose, { x: truth.x, y: truth.y, theta: truth.theta });
  s.answer.start.covariance.flat().forEach((v, i) => assert.ok(Math.abs(v - nav2[i]) < 1e-12, `covariance ${s.answer.start.covariance}`));
  const near = await s.spread(truth);
  assert.ok(near < 3, `particles within ${near} m of the start`);
  assert.equal(await page.locator('#track-started').textContent(), ` · started around (${truth.x.toFixed(2)}, ${truth.y.toFixed(2)}) m, σ 0.50 m, 0.50 m, 15°`);

  // Placed on the map: press 2 m to the left of the truth and drag up (+y); the map does not pan.
  await page.getByTestId('track-start').selectOption('placed');
  await page.waitForFunction(() => document.getElementById('track-start-hint').dataset.placing === 'true');
  assert.match(await page.getByTestId('track-start-hint').textContent(), /Press on the map/);
  const centre = await page.evaluate(() => window.vlgloc.view.map.getView().getCenter());
  const at = { x: truth.x - 2, y: truth.y };
  const [ax, ay] = await mapPixel(page, at.x, at.y);
  const [bx, by] = await mapPixel(page, at.x, at.y + 1.5);
  await page.mouse.move(ax, ay, { steps: 3 });
  await page.mouse.down();
  await page.mouse.move(bx, by, { steps: 10 });
  await page.mouse.up();
  await page.waitForFunction(() => document.getElementById('track-start-hint').dataset.placing === 'false');
  assert.deepEqual(await page.evaluate(() => window.vlgloc.view.map.getView().getCenter()), centre, 'placing does not pan the map');
  assert.match(await page.getByTestId('track-start-hint').textContent(), /Start placed at .* heading 90°/);
  await env.screenshot(page, 'track-start-placed');
  s = await firstFrame();
  const p = s.asked.start.pose;
  assert.ok(Math.hypot(p.x - at.x, p.y - at.y) < 0.1, `placed at ${JSON.stringify(p)}, pressed at ${JSON.stringify(at)}`);
  assert.ok(Math.abs(p.theta - Math.PI / 2) < 0.05, `heading ${p.theta}`);
  assert.equal(s.answer.start.pose.x, p.x);
  assert.ok((await s.spread(p)) < 3, 'the particles start near the placed pose');
  await page.close();
});
