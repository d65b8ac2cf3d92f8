// The map legend of the localization run shown: which run, the poses, the ellipse and the
// modes, the rays of the kind shown, and the heatmap's ramp.

import { el } from '../../util/dom.js';
import { RAY_COLORS, EXTENT_RAY_COLORS, POSE_COLORS, UNCERTAINTY_COLORS } from '../../util/colors.js';

/**
 * The legend's items for `run` ({result, excluded}) shown as `which` ('current' or
 * 'previous'), with extent rays (`extentRays`) or label rays.
 */
export function legendItems(run, which, extentRays) {
  const item = (color, text, dashed) =>
    el('div', { class: 'legend-item' }, el('span', { class: `legend-line${dashed ? ' dashed' : ''}`, style: `border-color:${color}` }), text);
  const rayItems = extentRays
    ? [
        item(EXTENT_RAY_COLORS.agree, 'extent ray hits a label where the camera saw it'),
        item(EXTENT_RAY_COLORS.contradict, 'extent ray hits a label the camera saw elsewhere'),
        item(EXTENT_RAY_COLORS.silent, 'says nothing (other label, wall, edge of an extent)', true),
      ]
    : [
        item(RAY_COLORS.match, 'ray hits a recognized label'),
        item(RAY_COLORS.miss, 'ray hits a label not recognized'),
        run.excluded.length ? item(RAY_COLORS.excluded, 'ray hits an excluded label') : null,
        item(RAY_COLORS.none, 'wall / nothing', true),
      ];
  const r = run.result;
  const items = [
    el('div', { class: 'legend-title' }, `showing: ${which} run${run.excluded.length ? ` (without ${run.excluded.join(', ')})` : ''}`),
    item(POSE_COLORS.estimate, r.refined ? 'estimate (refined)' : 'estimate'),
    r.refined ? item(POSE_COLORS.global, 'global step, before refinement') : null,
    item(r.ambiguous ? UNCERTAINTY_COLORS.ambiguous : UNCERTAINTY_COLORS.ellipse, `3-σ uncertainty ellipse${r.ambiguous ? ' (ambiguous)' : ''}`, r.ambiguous),
    (r.modes || []).length > 1 ? item(UNCERTAINTY_COLORS.mode, 'modes among the best hypotheses (share)') : null,
    r.ground_truth ? item(POSE_COLORS.ground_truth, 'ground truth') : null,
    ...rayItems,
    el('div', { class: 'legend-heat' }, el('span', { class: 'ramp' }), 'heatmap: likelihood (max over θ), low → high'),
  ];
  return items.filter(Boolean);
}
