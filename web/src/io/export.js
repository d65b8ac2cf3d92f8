// A printable PNG (or PDF page) of the labelled map: the whole map as the editor draws it (occupancy
// grid, backdrop, footprints with their labels) with a scale bar, and a legend beside it —
// the map's name and version, the date, and every label with its colour and count — to pin
// up in the back office.

import { labelColor, labelRgb } from '../util/colors.js';
import { canvasToPdf } from './pdf.js';

const LEGEND_W = 320;
const ROW_H = 24;
const PAD = 16;

/** Wait for the map to finish drawing. */
function rendered(map) {
  return new Promise((resolve) => {
    map.once('rendercomplete', resolve);
    map.render();
  });
}

/** Draw every layer canvas of the map onto `ctx` (OpenLayers' export recipe). */
function drawLayers(map, ctx) {
  for (const canvas of map.getViewport().querySelectorAll('.ol-layers canvas')) {
    if (!(canvas.width > 0)) continue;
    const opacity = canvas.parentNode.style.opacity || canvas.style.opacity;
    ctx.globalAlpha = opacity === '' ? 1 : Number(opacity);
    const transform = canvas.style.transform;
    const matrix = transform
      ? transform.match(/^matrix\(([^(]*)\)$/)[1].split(',').map(Number)
      : [parseFloat(canvas.style.width) / canvas.width, 0, 0, parseFloat(canvas.style.height) / canvas.height, 0, 0];
    ctx.setTransform(...matrix);
    ctx.drawImage(canvas, 0, 0);
  }
  ctx.globalAlpha = 1;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
}

function scaleBar(ctx, resolution, x, y) {
  const target = 160 * resolution;
  const nice = [0.5, 1, 2, 5, 10, 20, 50, 100].find((m) => m >= target / 2) ?? 100;
  const px = nice / resolution;
  ctx.fillStyle = 'rgba(255,255,255,0.85)';
  ctx.fillRect(x - 6, y - 22, px + 60, 32);
  ctx.fillStyle = '#111827';
  ctx.fillRect(x, y, px, 5);
  ctx.fillRect(x, y - 6, 2, 11);
  ctx.fillRect(x + px - 2, y - 6, 2, 11);
  ctx.font = '13px system-ui, sans-serif';
  ctx.fillText(`${nice} m`, x + px + 8, y + 6);
}

/**
 * Render and download the labelled map as a PNG, or with `format: 'pdf'` as one A4 PDF page.
 * Returns {filename, layout: {width, height, map: [w, h], swatches: [{label, x, y, rgb}]}}
 * (the layout is what the browser tests check).
 */
export async function exportPng(view, doc, name, editor, { format = 'png' } = {}) {
  const map = view.map;
  const selection = editor?.selectedAll() ?? [];
  editor?.select(null);
  const before = { center: map.getView().getCenter(), resolution: map.getView().getResolution() };
  view.fit();
  await rendered(map);
  const [mw, mh] = map.getSize();
  const counts = [...doc.labelCounts()];
  const width = mw + LEGEND_W;
  const height = Math.max(mh, PAD * 2 + 90 + counts.length * ROW_H);
  const canvas = document.createElement('canvas');
  canvas.width = width;
  canvas.height = height;
  const ctx = canvas.getContext('2d');
  ctx.fillStyle = '#ffffff';
  ctx.fillRect(0, 0, width, height);
  drawLayers(map, ctx);
  scaleBar(ctx, map.getView().getResolution(), PAD, mh - PAD - 4);

  // The legend.
  const x0 = mw + PAD;
  ctx.fillStyle = '#e5e7eb';
  ctx.fillRect(mw, 0, 1, height);
  ctx.fillStyle = '#111827';
  ctx.font = 'bold 18px system-ui, sans-serif';
  ctx.fillText(name, x0, PAD + 18);
  ctx.font = '12px system-ui, sans-serif';
  ctx.fillStyle = '#6b7280';
  ctx.fillText(`version ${doc.version ?? '—'}${doc.isDirty() ? ' + unsaved edits' : ''}`, x0, PAD + 38);
  ctx.fillText(`printed ${new Date().toLocaleString()}`, x0, PAD + 54);
  const total = counts.reduce((n, [, c]) => n + c, 0);
  ctx.fillText(`${counts.length} labels · ${total} footprints`, x0, PAD + 70);
  const swatches = [];
  counts.forEach(([label, count], i) => {
    const y = PAD + 90 + i * ROW_H;
    ctx.fillStyle = labelColor(label, 1);
    ctx.fillRect(x0, y, 18, 16);
    ctx.strokeStyle = '#111827';
    ctx.lineWidth = 1;
    ctx.strokeRect(x0 + 0.5, y + 0.5, 17, 15);
    ctx.fillStyle = '#111827';
    ctx.font = '14px system-ui, sans-serif';
    ctx.fillText(label, x0 + 28, y + 13);
    ctx.fillStyle = '#6b7280';
    ctx.fillText(String(count), mw + LEGEND_W - PAD - ctx.measureText(String(count)).width, y + 13);
    swatches.push({ label, x: x0 + 9, y: y + 8, rgb: labelRgb(label) });
  });

  map.getView().setCenter(before.center);
  map.getView().setResolution(before.resolution);
  editor?.setSelection(selection);

  const blob =
    format === 'pdf'
      ? await canvasToPdf(canvas, `${name} — labelled map`)
      : await new Promise((resolve) => canvas.toBlob(resolve, 'image/png'));
  const filename = `${name}-labelled-map.${format}`;
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = filename;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
  return { filename, layout: { width, height, map: [mw, mh], swatches } };
}
