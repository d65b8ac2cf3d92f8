// The ablation comparison: the previous run beside this one, each as a small map (occupancy,
// footprint outlines, heatmap, estimate and ground-truth arrows) with its exclusions and
// answer; clicking one shows that run on the map.

import { el } from '../../util/dom.js';
import { POSE_COLORS } from '../../util/colors.js';
import { fixed, deg } from '../../util/format.js';
import { answerPose } from '../../map/features/poses.js';

/**
 * The comparison's contents for the two runs, or null when there is only one.
 * @param {{current, previous, shown: 'current' | 'previous', grid, occupancy, doc, onShow: (which: string) => void}} what
 *   `grid` the map's grid, `occupancy` its image (or null), `onShow` called with the run clicked
 */
export function compareContents({ current, previous, shown, grid, occupancy, doc, onShow }) {
  if (!current || !previous) return null;
  const card = (which, run) => {
    const r = run.result;
    const canvas = el('canvas', { 'data-testid': `heatmap-${which}`, width: 240, height: 160 });
    const fig = el(
      'figure',
      { class: `compare-card${shown === which ? ' shown' : ''}`, 'data-testid': `compare-${which}`, 'data-excluded': run.excluded.join('|'), title: 'Show this run on the map' },
      canvas,
      el(
        'figcaption',
        {},
        el('b', {}, which === 'current' ? 'this run' : 'previous run'),
        el('div', {}, run.excluded.length ? `without ${run.excluded.join(', ')}` : 'all labels'),
        el('div', { class: 'muted' }, `${r.mode} · est ${fixed(r.x, 2)}, ${fixed(r.y, 2)}, ${deg(r.theta)}`),
        r.error_m !== null && r.error_m !== undefined ? el('div', { class: 'muted' }, `error ${fixed(r.error_m, 2)} m · ties ${r.estimate.ties}`) : el('div', { class: 'muted' }, `ties ${r.estimate.ties}`),
      ),
    );
    fig.addEventListener('click', () => onShow(which));
    drawMiniMap(canvas, { grid, occupancy, result: r, doc });
    return fig;
  };
  return [
    el('div', { class: 'compare-title' }, 'Compare (click one to show it on the map)'),
    el('div', { class: 'compare-row' }, card('previous', previous), card('current', current)),
  ];
}

/** Draw occupancy + heatmap + footprint outlines + pose arrows of a result into a canvas. */
function drawMiniMap(canvas, { grid, occupancy, result, doc }) {
  const ext = grid?.extent || result.heatmap?.extent;
  if (!ext) return;
  const [x0, y0, x1, y1] = ext;
  const W = canvas.width;
  const H = Math.max(40, Math.round((W * (y1 - y0)) / (x1 - x0)));
  canvas.height = H;
  const ctx = canvas.getContext('2d');
  const px = (x) => ((x - x0) / (x1 - x0)) * W;
  const py = (y) => ((y1 - y) / (y1 - y0)) * H;
  ctx.fillStyle = '#f3f4f6';
  ctx.fillRect(0, 0, W, H);
  ctx.imageSmoothingEnabled = false;
  if (occupancy) ctx.drawImage(occupancy, 0, 0, W, H);
  ctx.strokeStyle = 'rgba(17,24,39,0.55)';
  ctx.lineWidth = 1;
  for (const f of doc.features()) {
    const g = f.getGeometry();
    const polys = g.getType() === 'Polygon' ? [g.getCoordinates()] : g.getCoordinates();
    for (const poly of polys)
      for (const ring of poly) {
        ctx.beginPath();
        ring.forEach(([x, y], k) => (k ? ctx.lineTo(px(x), py(y)) : ctx.moveTo(px(x), py(y))));
        ctx.stroke();
      }
  }
  const drawPoses = () => {
    const arrow = (pose, color) => {
      if (!pose) return;
      const L = 0.8;
      const tx = pose.x + L * Math.cos(pose.theta);
      const ty = pose.y + L * Math.sin(pose.theta);
      ctx.strokeStyle = '#fff';
      ctx.lineWidth = 4;
      ctx.beginPath();
      ctx.moveTo(px(pose.x), py(pose.y));
      ctx.lineTo(px(tx), py(ty));
      ctx.stroke();
      ctx.strokeStyle = color;
      ctx.lineWidth = 2;
      ctx.stroke();
      ctx.fillStyle = color;
      ctx.beginPath();
      ctx.arc(px(pose.x), py(pose.y), 3.5, 0, 2 * Math.PI);
      ctx.fill();
    };
    arrow(result.ground_truth, POSE_COLORS.ground_truth);
    arrow(answerPose(result), POSE_COLORS.estimate);
  };
  if (result.heatmap?.png) {
    const img = new Image();
    img.onload = () => {
      const [hx0, hy0, hx1, hy1] = result.heatmap.extent;
      ctx.globalAlpha = 0.75;
      ctx.drawImage(img, px(hx0), py(hy1), px(hx1) - px(hx0), py(hy0) - py(hy1));
      ctx.globalAlpha = 1;
      drawPoses();
      canvas.dataset.heatmap = 'drawn';
    };
    img.src = result.heatmap.png;
  } else {
    drawPoses();
    canvas.dataset.heatmap = 'none';
  }
}
