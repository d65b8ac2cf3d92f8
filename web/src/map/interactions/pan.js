// Panning with one finger or the mouse, aware of the editor's touch gesture: one finger
// pans unless it started an edit, two fingers always pan (and pinch-zoom).

import DragPan from 'ol/interaction/DragPan.js';
import { noModifierKeys, primaryAction } from 'ol/events/condition.js';

/**
 * @param {() => ({multi: boolean, editing: boolean} | undefined)} gesture the touch gesture
 *   in progress (the editor's), read on every drag
 */
export function gestureAwareDragPan(gesture) {
  return new DragPan({
    condition: (e) => {
      const g = gesture();
      if (e.originalEvent.pointerType === 'touch' && g) return g.multi || !g.editing;
      return noModifierKeys(e) && primaryAction(e);
    },
  });
}
