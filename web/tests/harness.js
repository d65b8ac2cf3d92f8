// Browser-test harness. Builds nothing: it expects web/dist (npm run build) and the
// release binary (cargo build --release → target/release/vlgloc, or $VLGLOC_BIN, or
// $CARGO_TARGET_DIR/release/vlgloc). It copies maps/demo-store into a temporary maps
// directory (the bundled map is never touched), starts `vlgloc serve` on a free loopback
// port, launches headless Chromium (Debian's /usr/bin/chromium, or $CHROMIUM) with a fresh
// profile, and stops both afterwards.

import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { writeSupermarket } from './supermarket.js';

const here = path.dirname(fileURLToPath(import.meta.url));
export const WEB_DIR = path.resolve(here, '..');
export const REPO = path.resolve(WEB_DIR, '..');
export const DIST = path.join(WEB_DIR, 'dist');
export const RESULTS = path.join(WEB_DIR, 'test-results');
const DEMO = path.join(REPO, 'maps', 'demo-store');

const CHROMIUM_ARGS = [
  '--headless',
  '--no-sandbox',
  '--disable-gpu',
  '--disable-quic',
  '--no-first-run',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
];

function binary() {
  const candidates = [
    process.env.VLGLOC_BIN,
    process.env.CARGO_TARGET_DIR && path.join(path.resolve(REPO, process.env.CARGO_TARGET_DIR), 'release', 'vlgloc'),
    path.join(REPO, 'target', 'release', 'vlgloc'),
  ].filter(Boolean);
  const found = candidates.find((p) => fs.existsSync(p));
  if (!found)
    throw new Error(`no vlgloc binary: run \`cargo build --release\` or set VLGLOC_BIN (looked for ${candidates.join(', ')})`);
  return found;
}

export function freePort() {
  return new Promise((resolve, reject) => {
    const srv = net.createServer();
    srv.unref();
    srv.on('error', reject);
    srv.listen(0, '127.0.0.1', () => {
      const { port } = srv.address();
      srv.close(() => resolve(port));
    });
  });
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/**
 * Start the server (with `serveArgs` appended) and the browser. Returns a context object
 * with helpers; call stop().
 */
export async function startEnv({ serveArgs = [], contextOptions = {}, env: extraEnv = {} } = {}) {
  if (!fs.existsSync(path.join(DIST, 'index.html')))
    throw new Error(`${DIST}/index.html is missing: run \`npm run build\` in web/ first`);
  const bin = binary();
  fs.mkdirSync(RESULTS, { recursive: true });
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'vlgloc-web-test-'));
  const mapsDir = path.join(tmp, 'maps');
  fs.mkdirSync(mapsDir);
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const log = [];
  const server = spawn(bin, ['serve', '--maps', mapsDir, '--addr', `127.0.0.1:${port}`, '--web', DIST, ...serveArgs], {
    stdio: ['ignore', 'pipe', 'pipe'],
    // Loopback needs no edit token; make sure none leaks in from the environment.
    env: { ...Object.fromEntries(Object.entries(process.env).filter(([k]) => !['VLGLOC_EDIT_TOKEN', 'VLGLOC_LABEL_TOKEN'].includes(k))), ...extraEnv },
  });
  server.stdout.on('data', (d) => log.push(String(d)));
  server.stderr.on('data', (d) => log.push(String(d)));
  const killOnExit = () => server.kill('SIGKILL');
  process.on('exit', killOnExit);

  const deadline = Date.now() + 30_000;
  for (;;) {
    if (server.exitCode !== null) throw new Error(`vlgloc serve exited (${server.exitCode}):\n${log.join('')}`);
    try {
      const r = await fetch(`${base}/api/maps`);
      if (r.ok) break;
    } catch {
      /* not up yet */
    }
    if (Date.now() > deadline) throw new Error(`vlgloc serve did not answer within 30 s:\n${log.join('')}`);
    await sleep(100);
  }

  const profile = path.join(tmp, 'chromium-profile');
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: CHROMIUM_ARGS,
    viewport: { width: 1600, height: 1000 },
    ...contextOptions,
  });

  let mapCounter = 0;
  const env = {
    base,
    mapsDir,
    /** Scratch directory, removed by stop(). */
    tmp,
    context,
    log,
    /**
     * A fresh copy of the demo store under a new name; `mutate(collection)` may edit its
     * footprints.geojson first (e.g. add properties that must survive a save).
     */
    freshMap(prefix = 'test', mutate = null) {
      const name = `${prefix}-${++mapCounter}`;
      const dir = path.join(mapsDir, name);
      fs.cpSync(DEMO, dir, { recursive: true });
      fs.rmSync(path.join(dir, '.history'), { recursive: true, force: true });
      if (mutate) {
        const file = path.join(dir, 'footprints.geojson');
        const fc = JSON.parse(fs.readFileSync(file, 'utf8'));
        mutate(fc);
        fs.writeFileSync(file, JSON.stringify(fc, null, 2) + '\n');
      }
      return name;
    },
    /** A fresh supermarket-sized map (supermarket.js: 850 footprints, 117 labels). */
    supermarketMap(prefix = 'market') {
      const name = `${prefix}-${++mapCounter}`;
      writeSupermarket(path.join(mapsDir, name), DEMO);
      return name;
    },
    /** footprints.geojson of a map as it is on disk now. */
    readFootprints(name) {
      return JSON.parse(fs.readFileSync(path.join(mapsDir, name, 'footprints.geojson'), 'utf8'));
    },
    async api(method, url, { json, body, headers } = {}) {
      const r = await fetch(base + url, {
        method,
        headers: { ...(json ? { 'Content-Type': 'application/json' } : {}), ...headers },
        body: json ? JSON.stringify(json) : body,
      });
      const text = await r.text();
      let data = null;
      try {
        data = JSON.parse(text);
      } catch {
        /* not JSON */
      }
      return { status: r.status, data, text, headers: r.headers };
    },
    /** A new page on the editor with `map` open and ready. */
    async openEditor(map, { viewport } = {}) {
      const page = await context.newPage();
      if (viewport) await page.setViewportSize(viewport);
      page.on('pageerror', (e) => log.push(`[pageerror] ${e.message}\n`));
      page.on('console', (m) => m.type() === 'error' && log.push(`[console] ${m.text()}\n`));
      await page.goto(`${base}/#map=${encodeURIComponent(map)}`);
      await page.waitForFunction((m) => document.body.dataset.map === m, map, { timeout: 20_000 });
      // The occupancy image and the footprints are drawn once the map has rendered.
      await page.waitForFunction(() => window.vlgloc.view.map.isRendered(), null, { timeout: 10_000 });
      return page;
    },
    async screenshot(page, name) {
      await page.screenshot({ path: path.join(RESULTS, `${name}.png`) });
    },
    async stop() {
      await context.close().catch(() => {});
      server.kill('SIGINT');
      const exited = await Promise.race([
        new Promise((r) => server.once('exit', () => r(true))),
        sleep(5000).then(() => false),
      ]);
      if (!exited) server.kill('SIGKILL');
      process.off('exit', killOnExit);
      fs.rmSync(tmp, { recursive: true, force: true });
    },
  };
  return env;
}

/** Click at map coordinates (metres) with the real mouse. */
export async function clickMap(page, x, y, options = {}) {
  const [px, py] = await mapPixel(page, x, y);
  await page.mouse.move(px, py, { steps: 4 });
  await page.mouse.click(px, py, options);
}

export async function mapPixel(page, x, y) {
  const box = await page.locator('#map').boundingBox();
  const [px, py] = await page.evaluate(([x, y]) => window.vlgloc.pixelOf(x, y), [x, y]);
  return [box.x + px, box.y + py];
}

/** Draw a rectangle with the rectangle tool between two corners (map metres). */
export async function drawRectangle(page, [x0, y0], [x1, y1]) {
  await page.getByTestId('tool-rectangle').click();
  await clickMap(page, x0, y0);
  const [px, py] = await mapPixel(page, x1, y1);
  await page.mouse.move(px, py, { steps: 8 });
  await page.mouse.click(px, py);
}

/** Bounding box [minx, miny, maxx, maxy] of a Polygon feature's exterior ring. */
export function bbox(feature) {
  const ring = feature.geometry.coordinates[0];
  const xs = ring.map((p) => p[0]);
  const ys = ring.map((p) => p[1]);
  return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
}
