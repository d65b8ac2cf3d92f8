// A tracking replay's particles (a subsample), as small red dots.

import VectorLayer from 'ol/layer/Vector.js';
import VectorSource from 'ol/source/Vector.js';
import Feature from 'ol/Feature.js';
import Point from 'ol/geom/Point.js';
import { Style, Fill, Circle as CircleStyle } from 'ol/style.js';

const PARTICLE_STYLE = new Style({
  image: new CircleStyle({ radius: 1.8, fill: new Fill({ color: 'rgba(220, 38, 38, 0.55)' }) }),
});

export class ParticleLayer {
  constructor() {
    this.source = new VectorSource();
    this.layer = new VectorLayer({ source: this.source, className: 'particle-layer', style: PARTICLE_STYLE });
  }

  /** Show `particles` ([[x, y, θ, w], …]) instead of the ones shown. */
  show(particles) {
    this.source.clear();
    this.source.addFeatures(
      particles.map((p) => {
        const f = new Feature({ geometry: new Point([p[0], p[1]]) });
        f.set('kind', 'particle');
        return f;
      }),
    );
  }

  clear() {
    this.source.clear();
  }
}
