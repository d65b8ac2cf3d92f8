// The footprints: each filled in its label's colour with the label written inside (turned
// upright along tall, narrow shapes). The selection is drawn dashed and dark, the label
// picked in the label panel stands out (the others fade), and the advisor's footprints
// are outlined in pink.
//
// Labels are decluttered so they never print over each other, at any zoom (a supermarket
// has hundreds of footprints): a label is written only where its footprint, at the current
// zoom, holds at least half of its line's height and half of its length, and a label that
// would overlap one already placed is left out (OpenLayers' declutter, which places higher
// zIndex first: the selection, the highlighted label, then the labels that fit whole).

import VectorLayer from 'ol/layer/Vector.js';
import { Style, Fill, Stroke, Text } from 'ol/style.js';
import { getHeight, getWidth } from 'ol/extent.js';
import { labelColor } from '../../util/colors.js';

/** Pixels of the label's line (12–13 px text with its 3 px halo). */
const LINE_PX = 14;
/** A label may run this many times longer than its footprint before it is left out. */
const MAX_OVERRUN = 2;
/** Styles kept for reuse (one per label and state); far more than a map's labels. */
const STYLE_CACHE_MAX = 20_000;

const measure = document.createElement('canvas').getContext('2d');
const widths = new Map();
/** Width in pixels of `text` in `font` (cached: the style function runs per feature per frame). */
function textWidth(text, font) {
  const key = `${font}|${text}`;
  let w = widths.get(key);
  if (w === undefined) {
    measure.font = font;
    w = measure.measureText(text).width;
    if (widths.size > STYLE_CACHE_MAX) widths.clear();
    widths.set(key, w);
  }
  return w;
}

export class FootprintLayer {
  /**
   * @param {import('ol/source/Vector.js').default} source the document's footprints
   * @param {import('ol/Collection.js').default} selection the editor's selected features
   */
  constructor(source, selection) {
    this.selection = selection;
    /** Label highlighted from the label panel, or null. */
    this.highlightLabel = null;
    /** Footprint ids highlighted by the advisor. */
    this.advisorIds = new Set();
    this.layer = new VectorLayer({
      source,
      style: (f, res) => this.#style(f, res),
      updateWhileInteracting: true,
      declutter: true,
    });
    /** Styles by label and state (shared by every footprint in that state). */
    this.styles = new Map();
    selection.on(['add', 'remove'], () => this.layer.changed());
  }

  setHighlight(label) {
    this.highlightLabel = label;
    this.layer.changed();
  }

  setAdvisorHighlight(ids) {
    this.advisorIds = new Set(ids);
    this.layer.changed();
  }

  #style(feature, resolution) {
    const { label = '', id } = feature.get('props') || {};
    const selected = this.selection.getArray().includes(feature);
    const advised = this.advisorIds.has(id);
    const hl = this.highlightLabel;
    const dim = hl !== null && label !== hl;
    const strong = hl !== null && label === hl;
    const ext = feature.getGeometry().getExtent();
    const w = getWidth(ext) / resolution;
    const h = getHeight(ext) / resolution;
    const font = `${strong || selected ? 'bold 13px' : '12px'} system-ui, sans-serif`;
    const tw = textWidth(label, font);
    const vertical = h > w * 1.6 && tw > w;
    // Thin slivers and specks at this zoom get no label: it would cover the neighbours.
    const [along, across] = vertical ? [h, w] : [w, h];
    const text = label !== '' && across >= LINE_PX / 2 && tw <= along * MAX_OVERRUN;
    const fits = text && across >= LINE_PX && tw <= along;
    const key = `${label}|${selected}|${advised}|${dim}|${strong}|${text && vertical}|${text}|${fits}`;
    let style = this.styles.get(key);
    if (!style) {
      if (this.styles.size > STYLE_CACHE_MAX) this.styles.clear();
      style = footprintStyle({ label, selected, advised, dim, strong, font, text, fits, vertical });
      this.styles.set(key, style);
    }
    return style;
  }
}

function footprintStyle({ label, selected, advised, dim, strong, font, text, fits, vertical }) {
  return new Style({
    fill: new Fill({ color: labelColor(label, dim ? 0.15 : strong ? 0.8 : 0.55) }),
    stroke: new Stroke({
      color: selected ? '#111827' : advised ? '#db2777' : labelColor(label, dim ? 0.35 : 1),
      width: selected ? 3 : advised ? 4 : strong ? 2.5 : 1.5,
      lineDash: selected ? [6, 4] : advised ? [8, 4] : undefined,
    }),
    text: text
      ? new Text({
          text: label,
          font,
          fill: new Fill({ color: dim ? 'rgba(17,24,39,0.35)' : '#111827' }),
          stroke: new Stroke({ color: 'rgba(255,255,255,0.9)', width: 3 }),
          // The fit is decided above (overflow: false would measure rotated labels across).
          overflow: true,
          rotation: vertical ? -Math.PI / 2 : 0,
        })
      : undefined,
    zIndex: selected ? 3 : strong || advised ? 2 : fits ? 1 : 0,
  });
}
