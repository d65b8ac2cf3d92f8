// Stable colours per label (the same label always gets the same hue) and result colours.

function hash(text) {
  let h = 2166136261;
  for (let i = 0; i < text.length; i++) {
    h ^= text.charCodeAt(i);
    h = Math.imul(h, 16777619);
  }
  return h >>> 0;
}

/** [r, g, b] for a label. */
export function labelRgb(label) {
  const h = (hash(label || '') % 360) / 360;
  return hslToRgb(h, 0.62, 0.5);
}

export function labelColor(label, alpha = 1) {
  const [r, g, b] = labelRgb(label);
  return `rgba(${r}, ${g}, ${b}, ${alpha})`;
}

function hslToRgb(h, s, l) {
  const q = l < 0.5 ? l * (1 + s) : l + s - l * s;
  const p = 2 * l - q;
  const f = (t) => {
    t = (t + 1) % 1;
    if (t < 1 / 6) return p + (q - p) * 6 * t;
    if (t < 1 / 2) return q;
    if (t < 2 / 3) return p + (q - p) * (2 / 3 - t) * 6;
    return p;
  };
  return [f(h + 1 / 3), f(h), f(h - 1 / 3)].map((v) => Math.round(v * 255));
}

/** Ray colours: did the ray hit a label the camera recognized? */
export const RAY_COLORS = {
  match: '#16a34a', // hit a footprint whose label the camera recognized
  miss: '#dc2626', // hit a footprint the camera did not report
  excluded: '#a855f7', // hit a label excluded from this run (ablation)
  none: '#9ca3af', // hit a wall or nothing within range
};

/** Extent-ray colours: does what the ray hits agree with where the camera saw each label? */
export const EXTENT_RAY_COLORS = {
  agree: '#16a34a', // hits a label inside that label's reported extent
  contradict: '#dc2626', // hits a label the camera located elsewhere in the image
  silent: '#9ca3af', // says nothing: another label, a wall, nothing, or near an extent's edge
};

export const POSE_COLORS = {
  estimate: '#2563eb',
  ground_truth: '#f59e0b',
  global: '#93c5fd', // the global step's pose before refinement
  start: '#9333ea', // where a tracking session starts (placed, or the first ground truth)
};

/** The answer's uncertainty ellipse and the modes: confident, or ambiguous. */
export const UNCERTAINTY_COLORS = {
  ellipse: '#2563eb',
  ambiguous: '#ea580c',
  mode: '#7c3aed',
};
