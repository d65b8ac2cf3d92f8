// Numbers for people: fixed decimals, angles in degrees, '—' for a value that is missing.

/** `v` with `d` decimals, or '—' when it is null, undefined or NaN. */
export const fixed = (v, d) => (v === null || v === undefined || Number.isNaN(v) ? '—' : Number(v).toFixed(d));

/** An angle in radians as degrees with one decimal ("12.5°"), or '—'. */
export const deg = (rad) => (rad === null || rad === undefined ? '—' : `${((rad * 180) / Math.PI).toFixed(1)}°`);
