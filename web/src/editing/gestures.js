// Touch gestures on the map while editing: two fingers never edit (they pan and zoom, and
// an edit the first finger began is rolled back), a long press opens the context actions
// of the footprint under it, and so does a right-click with a mouse.

import Draw from 'ol/interaction/Draw.js';

/** Touch screens get finger-sized handles and tolerances. */
export const TOUCH = typeof navigator !== 'undefined' && navigator.maxTouchPoints > 0;

const LONG_PRESS_MS = 550;
const LONG_PRESS_SLOP_PX = 10;

/**
 * The touch gesture in progress: how many fingers are down, and whether it became a
 * two-finger gesture (pan/zoom) — which then never edits: edit interactions ignore its
 * moves, and an edit it started is rolled back.
 */
export class Gesture {
  constructor() {
    this.pointers = new Map();
    this.multi = false;
    this.editing = false;
  }
}

/**
 * An edit interaction that lets touch downs through to pan/zoom (so a second finger can
 * pinch) and ignores every move of a two-finger gesture.
 */
export function guarded(Base, gesture) {
  return class extends Base {
    handleDownEvent(e) {
      this.touchDown = e.originalEvent?.pointerType === 'touch';
      if (gesture.multi) return false;
      const handled = super.handleDownEvent(e);
      if (handled) gesture.editing = true;
      return handled;
    }
    handleDragEvent(e) {
      if (!gesture.multi) super.handleDragEvent(e);
    }
    handleUpEvent(e) {
      if (gesture.multi && this instanceof Draw) return false;
      return super.handleUpEvent(e);
    }
    stopDown(handled) {
      return this.touchDown ? false : super.stopDown(handled);
    }
  };
}

/**
 * Count the fingers on the editor's map (capture phase, before OpenLayers sees the event):
 * a second finger makes the gesture a pan/zoom; one finger held still is a long press,
 * which opens the context actions of the footprint under it (the editor's `context` event).
 * @param {import('./editor.js').Editor} editor
 */
export function watchGestures(editor) {
  const viewport = editor.map.getViewport();
  const g = editor.gesture;
  let press = null;
  const cancelPress = () => {
    if (press) clearTimeout(press.timer);
    press = null;
  };
  viewport.addEventListener(
    'pointerdown',
    (e) => {
      if (e.pointerType !== 'touch') {
        // A mouse or pen press after a pinch (hybrid devices) starts afresh.
        g.multi = false;
        g.editing = false;
        g.longPressed = false;
        return;
      }
      if (g.pointers.size === 0) {
        g.multi = false;
        g.editing = false;
        g.longPressed = false;
      }
      g.pointers.set(e.pointerId, [e.clientX, e.clientY]);
      if (g.pointers.size >= 2) {
        g.multi = true;
        // A pinch while drawing keeps the points placed so far and adds none (the
        // guarded Draw ignores this gesture's taps).
        cancelPress();
        return;
      }
      const rect = viewport.getBoundingClientRect();
      const pixel = [e.clientX - rect.left, e.clientY - rect.top];
      cancelPress();
      press = {
        start: [e.clientX, e.clientY],
        timer: setTimeout(() => {
          press = null;
          if (g.multi || editor.drawing || !['select', 'multi'].includes(editor.tool)) return;
          const hit = editor.featureAt(pixel);
          if (!hit) return;
          g.longPressed = true;
          if (!editor.selection.getArray().includes(hit)) editor.select(hit);
          editor.dispatchEvent(new CustomEvent('context', { detail: { x: e.clientX, y: e.clientY, feature: hit } }));
        }, LONG_PRESS_MS),
      };
    },
    true,
  );
  const moved = (e) => {
    if (e.pointerType !== 'touch' || !g.pointers.has(e.pointerId)) return;
    g.pointers.set(e.pointerId, [e.clientX, e.clientY]);
    if (press && Math.hypot(e.clientX - press.start[0], e.clientY - press.start[1]) > LONG_PRESS_SLOP_PX) cancelPress();
  };
  const lifted = (e) => {
    if (e.pointerType !== 'touch') return;
    g.pointers.delete(e.pointerId);
    cancelPress();
  };
  document.addEventListener('pointermove', moved, true);
  document.addEventListener('pointerup', lifted, true);
  document.addEventListener('pointercancel', lifted, true);
  // Right-click opens the same context actions with a mouse.
  viewport.addEventListener('contextmenu', (e) => {
    e.preventDefault();
    if (!['select', 'multi'].includes(editor.tool)) return;
    const hit = editor.featureAt(editor.map.getEventPixel(e));
    if (!hit) return;
    if (!editor.selection.getArray().includes(hit)) editor.select(hit);
    editor.dispatchEvent(new CustomEvent('context', { detail: { x: e.clientX, y: e.clientY, feature: hit } }));
  });
}
