// The editor's keyboard shortcuts: V R O P M pick a tool, Ctrl+Z / Ctrl+Shift+Z / Ctrl+Y
// undo and redo, Ctrl+S saves, Ctrl+D duplicates, Esc cancels or deselects, Backspace
// removes the last vertex of a polygon being drawn, Delete deletes the selection. Inputs
// keep their own keys (except Ctrl+S); an open dialog gets them all.

/**
 * @param {import('./editor.js').Editor} editor
 * @param {KeyboardEvent} e
 */
export function handleKey(editor, e) {
  const t = e.target;
  const typing = t instanceof HTMLElement && (t.isContentEditable || ['INPUT', 'TEXTAREA', 'SELECT'].includes(t.tagName));
  if (document.querySelector('dialog[open]')) return;
  const mod = e.ctrlKey || e.metaKey;
  const key = e.key.toLowerCase();
  if (mod && key === 's') {
    e.preventDefault();
    editor.dispatchEvent(new Event('save-request'));
    return;
  }
  if (typing) return; // inputs keep their own undo, Backspace and Escape
  if (mod && key === 'z') {
    e.preventDefault();
    if (e.shiftKey) editor.doRedo();
    else editor.doUndo();
  } else if (mod && key === 'y') {
    e.preventDefault();
    editor.doRedo();
  } else if (mod && key === 'd') {
    e.preventDefault();
    editor.dispatchEvent(new CustomEvent('action', { detail: { action: 'duplicate' } }));
  } else if (e.key === 'Escape') {
    editor.dispatchEvent(new Event('escape'));
    if (!editor.cancelDrawing()) {
      if (editor.tool !== 'select') editor.setTool('select');
      else editor.select(null);
    }
  } else if (e.key === 'Backspace' && editor.drawing && editor.tool === 'polygon') {
    e.preventDefault();
    editor.draw.removeLastPoint();
  } else if ((e.key === 'Delete' || e.key === 'Backspace') && editor.selected()) {
    e.preventDefault();
    editor.deleteSelected();
  } else if (!mod && !e.altKey) {
    const tool = { v: 'select', r: 'rectangle', o: 'rotated', p: 'polygon', m: 'multi' }[key];
    if (tool) editor.setTool(tool);
  }
}
