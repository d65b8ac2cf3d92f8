// The footprints: each filled in its label's colour with the label written inside (turned
// upright along tall, narrow shapes). The selection is drawn dashed and dark, the label
// picked in the label panel stands out (the others fade), and the advisor's footprints
// are outlined in pink.

import VectorLayer from 'ol/layer/Vector.js';
import { Style, Fill, Stroke, Text } from 'ol/style.js';
import { getHeight, getWidth } from 'ol/extent.js';
import { labelColor } from '../../util/colors.js';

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
    });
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
    const vertical = h > w * 1.6 && label.length * 6.5 > w;
    const fontPx = strong || selected ? 13 : 12;
    return new Style({
      fill: new Fill({ color: labelColor(label, dim ? 0.15 : strong ? 0.8 : 0.55) }),
      stroke: new Stroke({
        color: selected ? '#111827' : advised ? '#db2777' : labelColor(label, dim ? 0.35 : 1),
        width: selected ? 3 : advised ? 4 : strong ? 2.5 : 1.5,
        lineDash: selected ? [6, 4] : advised ? [8, 4] : undefined,
      }),
      text: new Text({
        text: label,
        font: `${strong || selected ? 'bold ' : ''}${fontPx}px system-ui, sans-serif`,
        fill: new Fill({ color: dim ? 'rgba(17,24,39,0.35)' : '#111827' }),
        stroke: new Stroke({ color: 'rgba(255,255,255,0.9)', width: 3 }),
        overflow: true,
        rotation: vertical ? -Math.PI / 2 : 0,
      }),
      zIndex: selected ? 3 : strong || advised ? 2 : 1,
    });
  }
}
