// The localization answer in words: mode and hypotheses, the estimate (refined or not) and
// the global step, the uncertainty, the modes and the ambiguity warning, the error against
// the ground truth, the scores, ties, the exclusions, timings and the Rerun recording.

import { el } from '../../util/dom.js';
import { POSE_COLORS } from '../../util/colors.js';
import { fixed, deg } from '../../util/format.js';
import { answerPose } from '../../map/features/poses.js';

const fmt = (v, d = 3) => fixed(v, d);

/** The summary's lines for `run` ({result, frame, excluded, excludeMode}). */
export function summaryLines(run) {
  const r = run.result;
  const est = answerPose(r);
  const lines = [
    el('div', { class: 'line' }, el('b', {}, `mode ${r.mode}`), ` · ${Number(r.hypotheses).toLocaleString('en')} hypotheses · seed ${r.seed} · ${r.estimate.estimator ?? ''}${run.frame ? ` · ${run.frame}` : ''}`),
    el(
      'div',
      { class: 'line estimate', 'data-testid': 'loc-estimate', 'data-x': est.x, 'data-y': est.y, 'data-theta': est.theta, 'data-refined': r.refined ? 'true' : 'false' },
      el('span', { class: 'dot', style: `background:${POSE_COLORS.estimate}` }),
      `estimate  x ${fmt(est.x)} m, y ${fmt(est.y)} m, θ ${deg(est.theta)}${r.refined ? ' (refined)' : ''}`,
    ),
  ];
  if (r.refined && r.global)
    lines.push(
      el(
        'div',
        { class: 'line muted', 'data-testid': 'loc-global' },
        `global step  x ${fmt(r.global.x)} m, y ${fmt(r.global.y)} m, θ ${deg(r.global.theta)} · moved ${fmt(Math.hypot(r.x - r.global.x, r.y - r.global.y))} m by refinement`,
      ),
    );
  const cov = r.covariance;
  if (cov) {
    const sd = (i) => Math.sqrt(Math.max(0, cov[i][i]));
    lines.push(
      el(
        'div',
        { class: 'line', 'data-testid': 'loc-uncertainty', 'data-sx': sd(0), 'data-sy': sd(1), 'data-st': sd(2) },
        `uncertainty  σx ${fmt(sd(0))} m, σy ${fmt(sd(1))} m, σθ ${deg(sd(2))} · 3-σ ellipse ${fmt(r.ellipse?.semi_major_m, 2)} × ${fmt(r.ellipse?.semi_minor_m, 2)} m`,
      ),
    );
  }
  if ((r.modes || []).length > 0)
    lines.push(
      el(
        'div',
        { class: 'line', 'data-testid': 'loc-modes', 'data-count': r.mode_count, 'data-search': r.search },
        `${r.mode_count} mode${r.mode_count === 1 ? '' : 's'} ${r.search === 'sampled' ? 'among the best hypotheses' : `over the whole map (search: ${r.search})`}: ` +
          r.modes.map((m) => `${Math.round(100 * m.share)}%${m.chosen ? ' (answer)' : ''}`).join(', '),
      ),
    );
  if (r.ambiguous)
    lines.push(
      el(
        'div',
        { class: 'verdict warn', 'data-testid': 'loc-ambiguous' },
        '⚠ ambiguous: another place explains the observation about as well; the ellipse spans those places — do not trust this pose without checking',
      ),
    );
  for (const w of r.warnings || []) lines.push(el('div', { class: 'verdict warn', 'data-testid': 'loc-warning' }, `⚠ ${w}`));
  if (r.ground_truth) {
    const gt = r.ground_truth;
    lines.push(
      el(
        'div',
        { class: 'line', 'data-testid': 'loc-ground-truth' },
        el('span', { class: 'dot', style: `background:${POSE_COLORS.ground_truth}` }),
        `ground truth  x ${fmt(gt.x)}, y ${fmt(gt.y)}, θ ${deg(gt.theta)} → error `,
        el('b', { 'data-testid': 'loc-error-m' }, `${fmt(r.error_m)} m`),
        `, ${deg(r.error_rad)}`,
      ),
    );
  }
  if (r.max_score !== null && r.max_score !== undefined)
    lines.push(
      el(
        'div',
        { class: 'line' },
        `S_max ${r.max_score} (mean ${fmt(r.mean_score, 2)}) · S at estimate ${r.score_at_estimate ?? '—'}` +
          (r.score_at_ground_truth !== null && r.score_at_ground_truth !== undefined ? ` · at ground truth ${r.score_at_ground_truth}` : ''),
      ),
    );
  if (r.extents) {
    const x = r.extents;
    lines.push(
      el(
        'div',
        { class: 'line', 'data-testid': 'loc-extents' },
        `extents: S + E/D max ${fmt(x.max_score, 2)} (mean ${fmt(x.mean_score, 2)}) · E at estimate ${x.extent_score_at_estimate}` +
          (x.extent_score_at_ground_truth !== null && x.extent_score_at_ground_truth !== undefined ? ` · at ground truth ${x.extent_score_at_ground_truth}` : '') +
          ` · τ ${x.params.tolerance_deg}°`,
      ),
    );
  }
  lines.push(
    el('div', { class: 'line' }, `ties ${r.estimate.ties} · spread ${fmt(r.estimate.tie_spread_m)} m / ${deg(r.estimate.tie_spread_rad)}${r.estimate.modes?.length > 1 ? ` · ${r.estimate.modes.length} modes` : ''}`),
  );
  lines.push(
    el(
      'div',
      { class: 'line', 'data-testid': 'loc-excluded' },
      `excluded labels: ${run.excluded.length ? run.excluded.join(', ') : 'none'}${run.excluded.length && run.excludeMode !== 'unlabel' ? ` (footprints ${run.excludeMode}d)` : ''}`,
    ),
  );
  const t = r.timings || {};
  lines.push(el('div', { class: 'line muted' }, `server time ${fmt(t.total_ms, 0)} ms${r.prepare_ms ? ` (map prepared once in ${fmt(r.prepare_ms, 0)} ms)` : ''}`));
  const rec = rerunLink(r.rerun);
  if (rec) lines.push(rec);
  return lines;
}

/** "open in Rerun" for a run recorded by `vlgloc serve --rerun …` (its recording id either
 * way; a link when the server hosts the web viewer, on this page's host). */
function rerunLink(rerun) {
  if (!rerun) return null;
  if (!rerun.recording_id) return el('div', { class: 'line muted', 'data-testid': 'loc-rerun' }, rerun.skipped || 'not recorded');
  const id = el('code', {}, rerun.recording_id);
  const viewer = rerun.web_viewer;
  if (!viewer) return el('div', { class: 'line muted', 'data-testid': 'loc-rerun' }, 'Rerun recording ', id);
  const host = window.location.hostname;
  const grpc = `rerun+http://${host}:${viewer.grpc_port}/proxy`;
  const href = `${window.location.protocol}//${host}:${viewer.web_port}/?url=${encodeURIComponent(grpc)}`;
  return el(
    'div',
    { class: 'line', 'data-testid': 'loc-rerun' },
    el('a', { href, target: '_blank', rel: 'noopener', 'data-testid': 'loc-rerun-link' }, 'open in Rerun'),
    ' · recording ',
    id,
  );
}
