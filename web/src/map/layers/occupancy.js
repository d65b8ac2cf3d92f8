// The occupancy grid: the map's PNG as a static image covering the grid's extent exactly,
// pixels not interpolated.

import ImageLayer from 'ol/layer/Image.js';
import ImageStatic from 'ol/source/ImageStatic.js';

export class OccupancyLayer {
  constructor() {
    this.layer = new ImageLayer({ className: 'occupancy-layer' });
  }

  /** Show the grid ({extent}) from `url` in `projection`, or nothing (no grid). */
  show(grid, url, projection) {
    this.layer.setSource(grid ? new ImageStatic({ url, imageExtent: grid.extent, projection, interpolate: false }) : null);
  }
}
