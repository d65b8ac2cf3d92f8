// A supermarket-sized map for the editor's scale tests (issue 34): 850 footprints in
// aisles over 120 m × 84 m with 117 distinct labels, an occupancy grid of that size
// (map.yaml + map.pgm at 0.1 m) and the demo store's rig. Deterministic: the same map on
// every run, so the measurements in docs/benchmarks.md can be retaken.

import fs from 'node:fs';
import path from 'node:path';

export const WIDTH_M = 120;
export const HEIGHT_M = 84;
const RES_M = 0.1;
const WALL_M = 0.2;

const KINDS = ['fresh', 'frozen', 'canned', 'dried', 'organic'];
const GOODS = [
  'fruit', 'vegetables', 'fish', 'meat', 'bread', 'pasta', 'rice', 'beans', 'soup', 'noodles',
  'juice', 'tea', 'coffee', 'milk', 'cheese', 'yogurt', 'snacks', 'sweets', 'cereal', 'spices',
  'sauces', 'cooking oil', 'flour', 'sugar',
];
/** 117 distinct labels, 8 to 17 characters long. */
export const LABELS = KINDS.flatMap((k) => GOODS.map((g) => `${k} ${g}`)).slice(0, 117);

// Gondola blocks: 5 across (16 m long, 3 m cross aisles), 21 rows (1.2 m deep, 2 m aisles),
// each gondola two faces of four 4 m segments: 5 × 21 × 8 = 840 footprints; 10 produce
// tables along the north wall make 850.
const BLOCKS = 5;
const BLOCK_M = 16;
const CROSS_AISLE_M = 3;
const ROWS = 21;
const DEPTH_M = 1.2;
const ROW_PITCH_M = DEPTH_M + 2;
const SEGMENTS = 4;
const X0 = (WIDTH_M - (BLOCKS * BLOCK_M + (BLOCKS - 1) * CROSS_AISLE_M)) / 2;
const Y0 = 8;

const rect = (x0, y0, x1, y1) => [[[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]];

/** The footprints as [id, [x0, y0, x1, y1]] boxes. */
function boxes() {
  const out = [];
  for (let row = 0; row < ROWS; row++) {
    const y = Y0 + row * ROW_PITCH_M;
    for (let b = 0; b < BLOCKS; b++) {
      const x = X0 + b * (BLOCK_M + CROSS_AISLE_M);
      const seg = BLOCK_M / SEGMENTS;
      for (let s = 0; s < SEGMENTS; s++) {
        const xs = x + s * seg;
        out.push([`g${row}-${b}-${s}-south`, [xs, y, xs + seg, y + DEPTH_M / 2]]);
        out.push([`g${row}-${b}-${s}-north`, [xs, y + DEPTH_M / 2, xs + seg, y + DEPTH_M]]);
      }
    }
  }
  for (let t = 0; t < 10; t++) {
    const x = X0 + t * 9.4;
    out.push([`produce-${t}`, [x, 77, x + 2.4, 78.6]]);
  }
  return out;
}

/** The GeoJSON of the map's footprints (label k·7 mod 117 cycles through every label). */
export function supermarketFootprints() {
  return {
    type: 'FeatureCollection',
    name: 'supermarket',
    features: boxes().map(([id, [x0, y0, x1, y1]], k) => ({
      type: 'Feature',
      properties: { id, label: LABELS[(k * 7) % LABELS.length] },
      geometry: { type: 'Polygon', coordinates: rect(x0, y0, x1, y1) },
    })),
  };
}

/** The occupancy grid as a binary PGM: walls and every footprint occupied (0), else free. */
function occupancyPgm() {
  const w = Math.round(WIDTH_M / RES_M);
  const h = Math.round(HEIGHT_M / RES_M);
  const cells = new Uint8Array(w * h).fill(254);
  const fill = (x0, y0, x1, y1) => {
    for (let r = Math.floor(y0 / RES_M); r < Math.ceil(y1 / RES_M); r++)
      for (let c = Math.floor(x0 / RES_M); c < Math.ceil(x1 / RES_M); c++)
        // PGM rows run from the top (largest y) down.
        cells[(h - 1 - r) * w + c] = 0;
  };
  fill(0, 0, WIDTH_M, WALL_M);
  fill(0, HEIGHT_M - WALL_M, WIDTH_M, HEIGHT_M);
  fill(0, 0, WALL_M, HEIGHT_M);
  fill(WIDTH_M - WALL_M, 0, WIDTH_M, HEIGHT_M);
  for (const [, b] of boxes()) fill(...b);
  return Buffer.concat([Buffer.from(`P5\n${w} ${h}\n255\n`), Buffer.from(cells)]);
}

/** Write the map into `dir` (created); `rigFrom` is a map directory whose rig.json is used. */
export function writeSupermarket(dir, rigFrom) {
  fs.mkdirSync(dir, { recursive: true });
  fs.writeFileSync(path.join(dir, 'footprints.geojson'), JSON.stringify(supermarketFootprints(), null, 1) + '\n');
  fs.writeFileSync(path.join(dir, 'map.pgm'), occupancyPgm());
  fs.writeFileSync(
    path.join(dir, 'map.yaml'),
    `image: map.pgm\nmode: trinary\nresolution: ${RES_M}\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n`,
  );
  fs.copyFileSync(path.join(rigFrom, 'rig.json'), path.join(dir, 'rig.json'));
}
