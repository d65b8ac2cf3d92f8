// A localization answer's heatmap: the likelihood (max over θ) per position, as the
// server's PNG over its extent, at the opacity chosen in the localize panel.

import ImageLayer from 'ol/layer/Image.js';
import ImageStatic from 'ol/source/ImageStatic.js';

export class HeatmapLayer {
  constructor() {
    this.layer = new ImageLayer({ opacity: 0.6, visible: false });
  }

  /** Show a heatmap ({png, extent}) in `projection`, or none (null). */
  show(heatmap, projection) {
    if (!heatmap) {
      this.layer.setVisible(false);
      this.layer.setSource(null);
      return;
    }
    this.layer.setSource(new ImageStatic({ url: heatmap.png, imageExtent: heatmap.extent, projection, interpolate: false }));
    this.layer.setVisible(true);
  }

  setOpacity(v) {
    this.layer.setOpacity(v);
  }
}
