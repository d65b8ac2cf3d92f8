// The localize panel's request: the options chosen in the panel and the input (frame,
// images, exclusions) made into one localization request, checked before it is sent, and
// sent — as multipart when it carries images, else as JSON.

import { api } from '../../api.js';
import { $ } from '../../util/dom.js';

/**
 * The request from the panel's options and `input`, or throws a message for the operator:
 * {opts (the JSON options), detections, scan, images (how many), sources (per camera: a
 * File, a frame image URL, or null), recognizer}.
 * @param {import('./input.js').LocalizeInput} input
 */
export function buildRequest(input) {
  const recognizer = $('loc-recognizer').value;
  const mode = $('loc-mode').value;
  const opts = {
    hypotheses: Number($('loc-hypotheses').value),
    seed: Math.max(0, Math.floor(Number($('loc-seed').value) || 0)),
  };
  if (mode !== 'auto') opts.mode = mode;
  const estimator = $('loc-estimator').value;
  if (estimator) opts.estimator = estimator;
  if (!$('loc-refine').checked) opts.refine = false;
  const search = $('loc-search').value;
  if (search !== 'sampled') opts.search = search;
  const excluded = input.excluded();
  if (excluded.length) opts.exclude_labels = excluded;
  const excludeMode = $('loc-exclude-mode').value;
  if (excluded.length && excludeMode !== 'unlabel') opts.exclude_mode = excludeMode;
  const frame = input.frame;
  const pose = frame?.pose;
  if (pose) opts.ground_truth = [pose.x, pose.y, pose.theta];
  // Names the demo frame, so a Rerun recording can show its camera images.
  if (frame?.id) opts.frame = frame.id;
  // Extents (where in the image each label is) are used when the detections have them.
  if (!$('loc-use-extents').checked) opts.extent = { enabled: false };

  let detections = null;
  if (recognizer === 'replay') {
    const text = $('loc-detections').value.trim();
    if (text) {
      try {
        detections = JSON.parse(text);
      } catch (e) {
        throw new Error(`The recorded detections are not valid JSON: ${e.message}`, { cause: e });
      }
    }
  }
  const scan = $('loc-use-scan').checked && frame?.scan ? frame.scan : null;
  const recognizes = recognizer === 'ocr' || recognizer === 'openai';
  if (recognizes) opts.recognizer = recognizer;
  if (recognizer === 'openai' && $('loc-vlm-extents').checked) opts.vlm_extents = true;
  // Dropped images win; otherwise a recognizer reads the demo frame's own images.
  const cameras = input.cameras;
  const sources = cameras.map((cam, i) => input.images[i]?.file ?? (recognizes ? input.frameImage(i, cam.name) : null));
  const images = sources.filter(Boolean).length;
  if (recognizes && images < cameras.length)
    throw new Error(`The ${recognizer} recognizer needs one image per camera: drop ${cameras.length} images, or pick a demo frame that has images.`);
  if (recognizer === 'replay' && !detections && !scan)
    throw new Error('Replay needs recorded detections: pick a demo frame or paste detections JSON.');
  return { opts, detections, scan, images, sources, recognizer };
}

/** Send `req` (from buildRequest) to localize on map `mapName`; resolves the server's answer. */
export async function sendRequest(mapName, req) {
  if (req.images) {
    const fd = new FormData();
    for (const [i, src] of req.sources.entries()) {
      if (!src) continue;
      if (typeof src === 'string') {
        const blob = await (await fetch(src)).blob();
        fd.append(`image${i}`, blob, src.split('/').pop());
      } else fd.append(`image${i}`, src, src.name);
    }
    if (req.detections) fd.append('detections', JSON.stringify(req.detections));
    if (req.scan) fd.append('scan', JSON.stringify(req.scan));
    fd.append('options', JSON.stringify(req.opts));
    return api.localizeUpload(mapName, fd);
  }
  const body = { ...req.opts };
  if (req.detections) body.detections = req.detections;
  if (req.scan) body.scan = req.scan;
  return api.localize(mapName, body);
}
