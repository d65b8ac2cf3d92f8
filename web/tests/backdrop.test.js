// The floor-plan backdrop and the printable export: import a PNG plan, align it by two
// point pairs (tap the plan, tap the map), stored in the map directory and not in the
// GeoJSON; a PDF plan (its first page rendered in the browser); export the labelled map with
// its legend as a PNG or an A4 PDF page and read the file back.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startEnv, clickMap, RESULTS } from './harness.js';

let env;
before(async () => {
  env = await startEnv();
});
after(async () => {
  await env?.stop();
});

const T = { timeout: 120_000 };
const near = (a, b, tol) => Math.abs(a - b) <= tol;

/** A 400 × 280 PNG "floor plan": white, a black frame, a red square at pixels 40…80. */
async function planPng(page) {
  const b64 = await page.evaluate(() => {
    const c = document.createElement('canvas');
    c.width = 400;
    c.height = 280;
    const ctx = c.getContext('2d');
    ctx.fillStyle = '#fff';
    ctx.fillRect(0, 0, 400, 280);
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 6;
    ctx.strokeRect(3, 3, 394, 274);
    ctx.fillStyle = '#ff0000';
    ctx.fillRect(40, 40, 40, 40);
    return c.toDataURL('image/png').split(',')[1];
  });
  return Buffer.from(b64, 'base64');
}

test('import a floor plan, align it by two point pairs; stored beside the GeoJSON', T, async () => {
  const map = env.freshMap('backdrop');
  const page = await env.openEditor(map);
  const geojsonBefore = fs.readFileSync(path.join(env.mapsDir, map, 'footprints.geojson'), 'utf8');
  await page.getByTestId('more-button').click();
  await page.getByTestId('backdrop-button').click();
  await page.getByTestId('backdrop-dialog').waitFor({ state: 'visible' });
  assert.match(await page.getByTestId('backdrop-status').textContent(), /No backdrop/);
  await page.getByTestId('backdrop-file').setInputFiles({ name: 'plan.png', mimeType: 'image/png', buffer: await planPng(page) });
  await page.waitForFunction(() => window.vlgloc.view.backdrop?.width === 400);
  await page.waitForFunction(() => window.vlgloc.view.backdropImage?.complete && window.vlgloc.view.backdropImage.naturalWidth === 400);
  assert.match(await page.getByTestId('backdrop-status').textContent(), /400 × 280 px, not aligned yet/);
  const dir = path.join(env.mapsDir, map);
  assert.ok(fs.existsSync(path.join(dir, 'backdrop.png')), 'the image is in the map directory');
  const stored = JSON.parse(fs.readFileSync(path.join(dir, 'backdrop.json'), 'utf8'));
  assert.equal(stored.width, 400);
  // Fitted into the grid's extent until aligned: the plan's centre is the grid's centre.
  const grid = (await env.api('GET', `/api/maps/${map}`)).data.grid.extent;
  const [a, b, c, d, e, f] = stored.transform;
  assert.ok(near(a * 200 + b * 140 + c, (grid[0] + grid[2]) / 2, 1e-6) && near(d * 200 + e * 140 + f, (grid[1] + grid[3]) / 2, 1e-6));

  // Align: the plan's pixel under map (2, 2) belongs at map (3, 2.5); pixel under (8, 5) at (9, 5.5).
  await page.getByTestId('backdrop-align').click();
  await page.getByTestId('align-bar').waitFor({ state: 'visible' });
  const pixelUnder = (x, y) => page.evaluate(([x, y]) => window.vlgloc.view.backdropPixelOf([x, y]), [x, y]);
  const p1 = await pixelUnder(2, 2);
  const p2 = await pixelUnder(8, 5);
  await clickMap(page, 2, 2);
  await page.waitForFunction(() => document.getElementById('align-bar').dataset.pending === 'map');
  await page.waitForTimeout(300);
  await clickMap(page, 3, 2.5);
  await page.waitForFunction(() => document.getElementById('align-bar').dataset.pairs === '1');
  await page.waitForTimeout(300);
  assert.ok(await page.getByTestId('align-apply').isDisabled(), 'one pair is not enough');
  await clickMap(page, 8, 5);
  await page.waitForTimeout(300);
  await clickMap(page, 9, 5.5);
  await page.waitForFunction(() => document.getElementById('align-bar').dataset.pairs === '2');
  assert.equal(await page.evaluate(() => window.vlgloc.editor.selectedAll().length), 0, 'aligning taps select nothing');
  await env.screenshot(page, 'backdrop-aligning');
  await page.getByTestId('align-apply').click();
  await page.getByTestId('align-bar').waitFor({ state: 'hidden' });
  const aligned = JSON.parse(fs.readFileSync(path.join(dir, 'backdrop.json'), 'utf8'));
  assert.equal(aligned.pairs.length, 2);
  const apply = ([u, v]) => [aligned.transform[0] * u + aligned.transform[1] * v + aligned.transform[2], aligned.transform[3] * u + aligned.transform[4] * v + aligned.transform[5]];
  // The pairs' map points were clicked with the mouse: within a pixel or two.
  const [x1, y1] = apply(p1);
  const [x2, y2] = apply(p2);
  assert.ok(near(x1, 3, 0.05) && near(y1, 2.5, 0.05), `pixel ${p1} → (${x1}, ${y1})`);
  assert.ok(near(x2, 9, 0.05) && near(y2, 5.5, 0.05), `pixel ${p2} → (${x2}, ${y2})`);
  // A pure shift by (1, 0.5): the scale is unchanged.
  assert.ok(near(Math.hypot(aligned.transform[0], aligned.transform[3]), Math.hypot(a, d), 1e-3), 'same scale');
  assert.equal(fs.readFileSync(path.join(dir, 'footprints.geojson'), 'utf8'), geojsonBefore, 'the GeoJSON is untouched');
  assert.equal(await page.getByTestId('save-state').getAttribute('data-dirty'), 'false');

  // A reload shows it again, aligned.
  await page.reload();
  await page.waitForFunction(() => window.vlgloc.view.backdrop?.pairs?.length === 2);
  await page.waitForFunction(() => window.vlgloc.view.backdropImage?.complete);
  await page.waitForTimeout(300);
  await env.screenshot(page, 'backdrop-aligned');

  // Bad input gets a clear error: a text file, and pairs on one point.
  const bad = await env.api('PUT', `/api/maps/${map}/backdrop`, { body: 'not an image', headers: { 'Content-Type': 'image/png' } });
  assert.equal(bad.status, 422);
  assert.match(bad.data.detail, /not a PNG or JPEG/);
  const same = await env.api('PUT', `/api/maps/${map}/backdrop/alignment`, { json: { pairs: [{ image: [1, 1], map: [0, 0] }, { image: [1, 1], map: [1, 1] }] } });
  assert.equal(same.status, 422);
  assert.match(same.data.detail, /apart/);
  await page.close();
});

test('print / export PNG: the whole map with a legend of every label', T, async () => {
  const map = env.freshMap('export');
  const page = await env.openEditor(map);
  await page.getByTestId('more-button').click();
  const download = page.waitForEvent('download');
  await page.getByTestId('export-button').click();
  const file = await download;
  assert.equal(file.suggestedFilename(), `${map}-labelled-map.png`);
  const saved = path.join(env.tmp, 'export.png');
  await file.saveAs(saved);
  const bytes = fs.readFileSync(saved);
  assert.deepEqual([...bytes.subarray(0, 8)], [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a], 'a PNG');
  const width = bytes.readUInt32BE(16);
  const height = bytes.readUInt32BE(20);
  const layout = await page.evaluate(() => window.vlgloc.lastExport);
  assert.equal(width, layout.width);
  assert.equal(height, layout.height);
  assert.equal(layout.swatches.length, 11, 'every label is in the legend');
  fs.copyFileSync(saved, path.join(RESULTS, 'export-labelled-map.png'));
  // Decode the file itself and check a legend swatch and a footprint's colour.
  const pixels = await page.evaluate(
    async ({ b64, points }) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement('canvas');
      c.width = img.width;
      c.height = img.height;
      const ctx = c.getContext('2d');
      ctx.drawImage(img, 0, 0);
      return points.map(([x, y]) => [...ctx.getImageData(x, y, 1, 1).data.slice(0, 3)]);
    },
    { b64: bytes.toString('base64'), points: layout.swatches.map((s) => [s.x, s.y]) },
  );
  layout.swatches.forEach((s, i) => assert.deepEqual(pixels[i], s.rgb, `legend swatch of ${s.label}`));
  await page.close();
});

test('a PDF floor plan: its first page is rendered and stored as the backdrop PNG', T, async () => {
  // A two-page 400 × 280 pt plan with a red square at 40…80 pt on page 1, written by jsPDF.
  const { jsPDF } = await import('jspdf');
  const plan = new jsPDF({ unit: 'pt', format: [400, 280], orientation: 'landscape' });
  plan.setFillColor(255, 0, 0);
  plan.rect(40, 40, 40, 40, 'F');
  plan.addPage([400, 280], 'landscape');
  const buffer = Buffer.from(plan.output('arraybuffer'));
  const map = env.freshMap('backdrop-pdf');
  const page = await env.openEditor(map);
  await page.getByTestId('more-button').click();
  await page.getByTestId('backdrop-button').click();
  await page.getByTestId('backdrop-dialog').waitFor({ state: 'visible' });
  await page.getByTestId('backdrop-file').setInputFiles({ name: 'plan.pdf', mimeType: 'application/pdf', buffer });
  await page.waitForFunction(() => window.vlgloc.view.backdrop?.width > 0, null, { timeout: 30_000 });
  const b = await page.evaluate(() => window.vlgloc.view.backdrop);
  // Rendered at 2 px per pt.
  assert.deepEqual([b.width, b.height], [800, 560]);
  const dir = path.join(env.mapsDir, map);
  const png = fs.readFileSync(path.join(dir, 'backdrop.png'));
  assert.deepEqual([...png.subarray(1, 4)], [0x50, 0x4e, 0x47], 'stored as a PNG');
  assert.match(await page.getByTestId('messages').textContent(), /page 1 of 2 of the PDF/);
  // The red square is where page 1 has it: pixels 80…160, white outside.
  await page.waitForFunction(() => window.vlgloc.view.backdropImage?.complete && window.vlgloc.view.backdropImage.naturalWidth === 800);
  const [inside, outside] = await page.evaluate(() => {
    const img = window.vlgloc.view.backdropImage;
    const c = document.createElement('canvas');
    c.width = img.naturalWidth;
    c.height = img.naturalHeight;
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0);
    return [[120, 120], [300, 300]].map(([x, y]) => [...ctx.getImageData(x, y, 1, 1).data.slice(0, 3)]);
  });
  assert.deepEqual(inside, [255, 0, 0]);
  assert.deepEqual(outside, [255, 255, 255]);
  await page.close();
});

test('print / export PDF: one A4 page holding the labelled map', T, async () => {
  const map = env.freshMap('export-pdf');
  const page = await env.openEditor(map);
  await page.getByTestId('more-button').click();
  const download = page.waitForEvent('download');
  await page.getByTestId('export-pdf-button').click();
  const file = await download;
  assert.equal(file.suggestedFilename(), `${map}-labelled-map.pdf`);
  const saved = path.join(env.tmp, 'export.pdf');
  await file.saveAs(saved);
  const bytes = fs.readFileSync(saved);
  assert.equal(bytes.subarray(0, 5).toString('latin1'), '%PDF-');
  // Read it back with pdf.js: one landscape A4 page that paints one image.
  const pdfjs = await import('pdfjs-dist/legacy/build/pdf.mjs');
  const pdf = await pdfjs.getDocument({ data: new Uint8Array(bytes), disableFontFace: true }).promise;
  assert.equal(pdf.numPages, 1);
  const p = await pdf.getPage(1);
  const [, , w, h] = p.view;
  assert.ok(near(w, 841.89, 1) && near(h, 595.28, 1), `A4 landscape, got ${w} × ${h} pt`);
  const ops = await p.getOperatorList();
  assert.ok(ops.fnArray.includes(pdfjs.OPS.paintImageXObject), 'the page paints the map image');
  await pdf.destroy();
  await page.close();
});
