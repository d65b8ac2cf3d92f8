// The floor-plan backdrop: an imported plan image drawn under the footprints with its
// image → map transform (any rotation, scale, shear), redrawn for every view.

import ImageLayer from 'ol/layer/Image.js';
import ImageCanvasSource from 'ol/source/ImageCanvas.js';

export class BackdropLayer extends EventTarget {
  constructor() {
    super();
    this.layer = new ImageLayer({ className: 'backdrop-layer', visible: false });
    /** The backdrop shown ({width, height, transform, opacity, pairs, …}), or null. */
    this.current = null;
    /** Its image element, once one was shown. */
    this.image = undefined;
  }

  /**
   * Show a backdrop ({width, height, transform: [a, b, c, d, e, f], opacity}, map point =
   * (a u + b v + c, d u + e v + f) for image pixel (u, v)) from `url` in `projection`, or
   * none. Fires `loaded` when its image has arrived.
   */
  show(backdrop, url, projection) {
    this.current = backdrop && !backdrop.error ? backdrop : null;
    if (!this.current) {
      this.layer.setSource(null);
      this.layer.setVisible(false);
      return;
    }
    const img = new Image();
    const [a, b, c, d, e, f] = backdrop.transform;
    const source = new ImageCanvasSource({
      projection,
      ratio: 1,
      canvasFunction: (extent, resolution, pixelRatio, size) => {
        const canvas = document.createElement('canvas');
        canvas.width = size[0];
        canvas.height = size[1];
        if (img.complete && img.naturalWidth) {
          const ctx = canvas.getContext('2d');
          const s = size[0] / (extent[2] - extent[0]);
          ctx.imageSmoothingEnabled = true;
          ctx.setTransform(s * a, -s * d, s * b, -s * e, s * (c - extent[0]), s * (extent[3] - f));
          ctx.drawImage(img, 0, 0);
        }
        return canvas;
      },
    });
    img.onload = () => {
      source.changed();
      this.dispatchEvent(new Event('loaded'));
    };
    img.src = url;
    this.image = img;
    this.layer.setSource(source);
    this.layer.setOpacity(backdrop.opacity ?? 0.5);
    this.layer.setVisible(true);
  }

  /** Image pixel under a map point, by the current transform (for alignment). */
  pixelOf([x, y]) {
    const [a, b, c, d, e, f] = this.current.transform;
    const det = a * e - b * d;
    const dx = x - c;
    const dy = y - f;
    return [(e * dx - b * dy) / det, (-d * dx + a * dy) / det];
  }
}
