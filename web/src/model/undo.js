// Undo/redo as a stack of document snapshots: every finished edit (draw, vertex move,
// drag, delete, relabel, rename, dropping a label from recognition) commits one. The documents are small (hundreds of
// footprints), so whole snapshots are simpler and safer than inverse operations.

const LIMIT = 200;

export class UndoStack extends EventTarget {
  /** @param {import('./footprint_doc.js').FootprintDoc} doc */
  constructor(doc) {
    super();
    this.doc = doc;
    this.reset();
  }

  /** Start over from the document's current state (after load). */
  reset() {
    this.past = [];
    this.future = [];
    this.present = this.doc.undoState();
    this.#changed();
  }

  /** Record the document's current state as one step, if it changed. */
  commit() {
    const now = this.doc.undoState();
    if (now === this.present) return false;
    this.past.push(this.present);
    if (this.past.length > LIMIT) this.past.shift();
    this.present = now;
    this.future = [];
    this.#changed();
    return true;
  }

  canUndo() {
    return this.past.length > 0;
  }

  canRedo() {
    return this.future.length > 0;
  }

  undo() {
    if (!this.canUndo()) return false;
    this.future.push(this.present);
    this.present = this.past.pop();
    this.doc.restoreUndoState(this.present);
    this.#changed();
    return true;
  }

  redo() {
    if (!this.canRedo()) return false;
    this.past.push(this.present);
    this.present = this.future.pop();
    this.doc.restoreUndoState(this.present);
    this.#changed();
    return true;
  }

  #changed() {
    this.dispatchEvent(new Event('change'));
  }
}
