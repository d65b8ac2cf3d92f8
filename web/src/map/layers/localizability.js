// The advisor's Localizability layer: VLG-Loc's expected error per position, as the
// server's PNG over its extent.

import ImageLayer from 'ol/layer/Image.js';
import ImageStatic from 'ol/source/ImageStatic.js';

export class LocalizabilityLayer {
  constructor() {
    this.layer = new ImageLayer({ opacity: 0.55, visible: false, className: 'localizability-layer' });
  }

  /** Show the advisor's layer ({png, extent}) in `projection`, or hide it (null, or no map yet). */
  show(layer, projection) {
    if (!layer || !projection) {
      this.layer.setVisible(false);
      return;
    }
    // The same image again (an assessment that changed nothing) keeps its source.
    if (this.layer.get('png') !== layer.png) {
      this.layer.setSource(new ImageStatic({ url: layer.png, imageExtent: layer.extent, projection, interpolate: false }));
      this.layer.set('png', layer.png);
    }
    this.layer.setVisible(true);
  }
}
