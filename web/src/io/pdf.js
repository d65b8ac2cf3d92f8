// PDF in and out, in the browser: a floor plan's PDF page becomes the PNG the server stores
// as the backdrop (pdf.js renders it), and the printable labelled map can be saved as a PDF
// page (jsPDF). Both libraries are loaded only when a PDF is asked for.

/** The longest side, pixels, of a rendered PDF page (the server caps backdrop images too). */
const MAX_SIDE_PX = 4096;

/** Is `file` a PDF (by type, or by name when the browser gives no type)? */
export function isPdf(file) {
  return file.type === 'application/pdf' || /\.pdf$/i.test(file.name);
}

/**
 * Render page `page` (1-based) of a PDF file to a PNG File named after it. Returns
 * {file, pages, width, height}.
 */
export async function pdfPageToPng(file, page = 1) {
  const pdfjs = await import('pdfjs-dist');
  const { default: workerUrl } = await import('pdfjs-dist/build/pdf.worker.min.mjs?url');
  pdfjs.GlobalWorkerOptions.workerSrc = workerUrl;
  const pdf = await pdfjs.getDocument({ data: new Uint8Array(await file.arrayBuffer()) }).promise;
  try {
    if (page < 1 || page > pdf.numPages) throw new Error(`${file.name} has ${pdf.numPages} page(s), not a page ${page}`);
    const p = await pdf.getPage(page);
    const base = p.getViewport({ scale: 1 });
    // 144 dpi for a plan's lines, within the cap.
    const scale = Math.min(2, MAX_SIDE_PX / Math.max(base.width, base.height));
    const viewport = p.getViewport({ scale });
    const canvas = document.createElement('canvas');
    canvas.width = Math.round(viewport.width);
    canvas.height = Math.round(viewport.height);
    const ctx = canvas.getContext('2d');
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    await p.render({ canvasContext: ctx, viewport, canvas }).promise;
    const blob = await new Promise((resolve) => canvas.toBlob(resolve, 'image/png'));
    const name = `${file.name.replace(/\.pdf$/i, '')}-page${page}.png`;
    return { file: new File([blob], name, { type: 'image/png' }), pages: pdf.numPages, width: canvas.width, height: canvas.height };
  } finally {
    await pdf.destroy();
  }
}

/** One PDF page (A4, the map's orientation) holding `canvas`, fitted with a margin: a Blob. */
export async function canvasToPdf(canvas, title) {
  const { jsPDF } = await import('jspdf');
  const landscape = canvas.width >= canvas.height;
  const pdf = new jsPDF({ orientation: landscape ? 'landscape' : 'portrait', unit: 'mm', format: 'a4' });
  pdf.setProperties({ title, creator: 'vlgloc editor' });
  const [pw, ph] = [pdf.internal.pageSize.getWidth(), pdf.internal.pageSize.getHeight()];
  const margin = 10;
  const s = Math.min((pw - 2 * margin) / canvas.width, (ph - 2 * margin) / canvas.height);
  const [w, h] = [canvas.width * s, canvas.height * s];
  pdf.addImage(canvas, 'PNG', (pw - w) / 2, (ph - h) / 2, w, h);
  return pdf.output('blob');
}
