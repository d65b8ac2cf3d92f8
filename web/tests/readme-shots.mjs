// The README's "For store staff" screenshots (docs/img/staff-*.png), taken on a touch
// tablet viewport against a copy of the demo store: `node tests/readme-shots.mjs` after
// `npm run build`, with VLGLOC_BIN set as for the tests. Not part of `npm test`.
import fs from 'node:fs';
import path from 'node:path';
import { startEnv, REPO } from './harness.js';

const OUT = path.join(REPO, 'docs', 'img');
const env = await startEnv({ contextOptions: { hasTouch: true, deviceScaleFactor: 0.75 } });
const px = async (page, x, y) => {
  const box = await page.locator('#map').boundingBox();
  const [u, v] = await page.evaluate(([x, y]) => window.vlgloc.pixelOf(x, y), [x, y]);
  return [box.x + u, box.y + v];
};
const tap = async (page, x, y) => page.touchscreen.tap(...(await px(page, x, y)));
try {
  fs.mkdirSync(OUT, { recursive: true });
  const map = env.freshMap('store');
  // 1. Portrait: a gondola tapped, the label palette in the sheet.
  let page = await env.openEditor(map, { viewport: { width: 820, height: 1180 } });
  await tap(page, 5.4, 3.4);
  await page.waitForFunction(() => document.getElementById('footprint-id').textContent === 'gondola-2-south');
  await page.waitForTimeout(400);
  await page.screenshot({ path: path.join(OUT, 'staff-tablet-relabel.png') });
  await page.close();

  // 2. Landscape: selection mode, two gondolas selected, the long-press menu.
  page = await env.openEditor(map, { viewport: { width: 1180, height: 820 } });
  await page.getByTestId('tool-multi').tap();
  await tap(page, 5.4, 5.1);
  await page.waitForTimeout(350);
  await tap(page, 5.4, 3.4);
  await page.waitForFunction(() => window.vlgloc.editor.selectedAll().length === 2);
  const cdp = await page.context().newCDPSession(page);
  const [x, y] = await px(page, 6.5, 3.4);
  await cdp.send('Input.dispatchTouchEvent', { type: 'touchStart', touchPoints: [{ x, y, id: 0 }] });
  await page.waitForTimeout(800);
  await cdp.send('Input.dispatchTouchEvent', { type: 'touchEnd', touchPoints: [] });
  await page.getByTestId('context-menu').waitFor({ state: 'visible' });
  await page.screenshot({ path: path.join(OUT, 'staff-tablet-actions.png') });
  await page.close();

  // 3. A floor plan under the map (drawn here from the occupancy grid, tinted), aligned.
  page = await env.openEditor(map, { viewport: { width: 1180, height: 820 } });
  const plan = await page.evaluate(async (name) => {
    const img = new Image();
    img.src = `/api/maps/${name}/occupancy.png`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width * 2;
    c.height = img.height * 2;
    const ctx = c.getContext('2d');
    ctx.fillStyle = '#fff8e1';
    ctx.fillRect(0, 0, c.width, c.height);
    ctx.globalCompositeOperation = 'multiply';
    ctx.drawImage(img, 0, 0, c.width, c.height);
    ctx.globalCompositeOperation = 'source-over';
    ctx.strokeStyle = '#1d4ed8';
    ctx.lineWidth = 3;
    for (let k = 1; k < 10; k++) {
      ctx.beginPath();
      ctx.moveTo((k * c.width) / 10, 0);
      ctx.lineTo((k * c.width) / 10, c.height);
      ctx.stroke();
    }
    ctx.font = 'bold 28px sans-serif';
    ctx.fillStyle = '#1d4ed8';
    ctx.fillText('FLOOR PLAN  rev. B', 40, c.height - 40);
    return c.toDataURL('image/png').split(',')[1];
  }, map);
  await page.getByTestId('more-button').tap();
  await page.getByTestId('backdrop-button').tap();
  await page.getByTestId('backdrop-file').setInputFiles({ name: 'plan.png', mimeType: 'image/png', buffer: Buffer.from(plan, 'base64') });
  await page.waitForFunction(() => window.vlgloc.view.backdropImage?.complete && window.vlgloc.view.backdropImage.naturalWidth > 0);
  await page.getByTestId('backdrop-align').tap();
  await tap(page, 0.2, 0.2);
  await page.waitForTimeout(350);
  await tap(page, 0.3, 0.1);
  await page.waitForTimeout(350);
  await tap(page, 9.8, 6.8);
  await page.waitForTimeout(350);
  await page.screenshot({ path: path.join(OUT, 'staff-floor-plan.png') });
  await page.close();
  for (const f of fs.readdirSync(OUT)) console.log(f, fs.statSync(path.join(OUT, f)).size);
} finally {
  console.log(env.log.filter((l) => l.includes('[page')).join(''));
  await env.stop();
}
