// `vlgloc serve --rerun web`: each localization links to the hosted Rerun web viewer, and
// that viewer loads in headless Chromium.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startEnv, freePort } from './harness.js';

let env;
let grpcPort;
let webPort;
before(async () => {
  grpcPort = await freePort();
  webPort = await freePort();
  env = await startEnv({
    serveArgs: ['--rerun', 'web', '--rerun-grpc-port', String(grpcPort), '--rerun-web-port', String(webPort)],
  });
});
after(async () => {
  await env?.stop();
});

test('a localization links to its recording in the hosted Rerun web viewer', { timeout: 240_000 }, async () => {
  const map = env.freshMap('rerun');
  const page = await env.openEditor(map);
  await page.waitForSelector('[data-testid=loc-frame] option[value="frame-01"]', { state: 'attached' });
  await page.getByTestId('loc-frame').selectOption('frame-01');
  await page.getByTestId('loc-hypotheses').selectOption('200000');
  const response = page.waitForResponse((r) => r.url().endsWith('/localize'));
  await page.getByTestId('loc-run').click();
  const res = await response;
  assert.equal(res.status(), 200, await res.text());
  const body = await res.json();
  assert.match(body.rerun.recording_id, /^localize-/);

  const link = page.getByTestId('loc-rerun-link');
  await link.waitFor({ state: 'visible' });
  const href = await link.getAttribute('href');
  const grpc = `rerun+http://127.0.0.1:${grpcPort}/proxy`;
  assert.equal(href, `http://127.0.0.1:${webPort}/?url=${encodeURIComponent(grpc)}`);
  assert.match(await page.getByTestId('loc-rerun').textContent(), new RegExp(body.rerun.recording_id));
  await env.screenshot(page, 'rerun-link');

  // The viewer itself: its page, its Wasm bundle, then its canvas.
  const viewer = await env.context.newPage();
  const problems = [];
  viewer.on('pageerror', (e) => problems.push(e.message));
  const r = await viewer.goto(href);
  assert.equal(r.status(), 200);
  await viewer.waitForSelector('canvas', { state: 'attached', timeout: 180_000 });
  await viewer.waitForTimeout(5_000);
  await env.screenshot(viewer, 'rerun-web-viewer');
  assert.deepEqual(problems, [], 'the viewer runs without page errors');
});
