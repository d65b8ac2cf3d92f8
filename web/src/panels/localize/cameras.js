// The per-camera cards of a localization answer: the camera's image with a band per label
// extent it reported (hovering one picks out its extent rays on the map), what it
// recognized against what the map predicts at the estimate (and at the ground truth), and
// a verdict.

import { el, chips } from '../../util/dom.js';
import { labelColor } from '../../util/colors.js';
import { fixed, deg } from '../../util/format.js';
import { rayStatus } from '../../map/features/rays.js';

/**
 * One card per camera of `run` ({result, thumbs}).
 * @param {import('../../map/view.js').MapView} view where the extent rays are highlighted
 */
export function cameraCards(run, view) {
  const r = run.result;
  const hasGt = !!r.ground_truth;
  return (r.cameras || []).map((cam, i) => {
    const recognized = cam.recognized || [];
    const predicted = cam.predicted_at_estimate || [];
    const predictedGt = cam.predicted_at_ground_truth;
    const wrongAtEst = recognized.filter((l) => !predicted.includes(l));
    const wrongAtGt = hasGt && predictedGt ? recognized.filter((l) => !predictedGt.includes(l)) : [];
    const predictedClass = (l) => (recognized.includes(l) ? 'ok' : (cam.excluded || []).includes(l) ? 'excluded' : 'missed');
    const rays = (r.rays?.estimate || []).filter((ray) => ray.camera === i).map((ray) => rayStatus(ray, r.cameras));
    const verdict = wrongAtGt.length
      ? el('div', { class: 'verdict bad', 'data-testid': `camera-${i}-verdict` }, `✗ ${wrongAtGt.join(', ')} cannot be seen from the ground truth: likely misrecognized`)
      : wrongAtEst.length
        ? el('div', { class: 'verdict bad', 'data-testid': `camera-${i}-verdict` }, `✗ ${wrongAtEst.join(', ')} not visible from the estimate`)
        : (cam.unmatched || []).length
          ? el('div', { class: 'verdict warn', 'data-testid': `camera-${i}-verdict` }, `⚠ names not on the map: ${cam.unmatched.join(', ')}`)
          : el('div', { class: 'verdict ok', 'data-testid': `camera-${i}-verdict` }, '✓ consistent with the estimate');
    const thumb = run.thumbs[i]
      ? el('img', { src: run.thumbs[i], alt: `${cam.name} camera image`, 'data-testid': `camera-${i}-thumb` })
      : el('div', { class: 'placeholder', 'data-testid': `camera-${i}-thumb` }, 'no image');
    const bands = (r.extents?.reported?.[i] || []).map((x) => extentBand(x, i, view));
    return el(
      'div',
      { class: 'camera', 'data-testid': `camera-${i}`, 'data-camera': cam.name, 'data-wrong': wrongAtGt.length || wrongAtEst.length ? 'true' : 'false' },
      el('div', { class: 'thumb' }, thumb, ...bands),
      el(
        'div',
        { class: 'cam-body' },
        el('h3', {}, `${i} · ${cam.name}`, el('span', { class: 'muted ray-count' }, ` ${rays.filter((s) => s === 'match').length}/${rays.length} rays on recognized labels`)),
        el('div', { class: 'kv' }, el('span', { class: 'key' }, 'recognized'),
          chips(recognized, { testid: `camera-${i}-recognized`, classify: (l) => (predicted.includes(l) ? 'ok' : 'bad') })),
        (cam.unmatched || []).length
          ? el('div', { class: 'kv' }, el('span', { class: 'key' }, 'unmatched'), chips(cam.unmatched, { testid: `camera-${i}-unmatched`, classify: () => 'unmatched' }))
          : el('div', { class: 'kv' }, el('span', { class: 'key' }, 'unmatched'), chips([], { testid: `camera-${i}-unmatched`, empty: 'none' })),
        (cam.excluded || []).length
          ? el('div', { class: 'kv' }, el('span', { class: 'key' }, 'excluded'), chips(cam.excluded, { testid: `camera-${i}-excluded`, classify: () => 'excluded' }))
          : null,
        el('div', { class: 'kv' }, el('span', { class: 'key' }, 'map predicts'),
          chips(predicted, { testid: `camera-${i}-predicted`, classify: predictedClass, empty: 'nothing' })),
        hasGt && predictedGt
          ? el('div', { class: 'kv' }, el('span', { class: 'key' }, 'at truth'),
              chips(predictedGt, { testid: `camera-${i}-predicted-gt`, classify: predictedClass, empty: 'nothing' }))
          : null,
        verdict,
      ),
    );
  });
}

/** Where in camera `i`'s image a label was seen (`x`: {label, extent: [u0, u1], yaw_rad}): a band over the thumbnail. */
function extentBand(x, i, view) {
  const [u0, u1] = x.extent;
  const band = el(
    'div',
    {
      class: 'extent',
      'data-testid': `camera-${i}-extent`,
      'data-label': x.label,
      'data-u0': u0,
      'data-u1': u1,
      title: `${x.label}: [${fixed(u0, 2)}, ${fixed(u1, 2)}] of the image width, bearings ${deg(x.yaw_rad[0])} to ${deg(x.yaw_rad[1])}`,
      style: `left:${(100 * u0).toFixed(2)}%;width:${Math.max(0.5, 100 * (u1 - u0)).toFixed(2)}%;border-color:${labelColor(x.label)};background:${labelColor(x.label, 0.25)}`,
    },
    el('span', {}, x.label),
  );
  // Hovering a band picks out the extent rays that fall in it.
  band.addEventListener('mouseenter', () => view.highlightExtent(i, x.label));
  band.addEventListener('mouseleave', () => view.highlightExtent(null, null));
  return band;
}
