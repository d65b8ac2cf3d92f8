// The localize panel: pick a demo frame or drop three camera images, choose the
// recognizer and options, run, and inspect the answer: heatmap overlay, estimate and
// ground-truth arrows, rays coloured by recognition, and per camera what it recognized
// versus what the map predicts at the estimate. Rerunning keeps the previous result, so an
// ablation (excluded labels) is compared side by side.

import { api, ApiError } from './api.js';
import { $, el, chips } from './dom.js';
import { RAY_COLORS, EXTENT_RAY_COLORS, POSE_COLORS, UNCERTAINTY_COLORS, labelColor } from './colors.js';
import { rayStatus, answerPose } from './mapview.js';

const IMAGE_RE = /\.(png|jpe?g)$/i;
const fmt = (v, d = 3) => (v === null || v === undefined || Number.isNaN(v) ? '—' : Number(v).toFixed(d));
const deg = (rad) => (rad === null || rad === undefined ? '—' : `${((rad * 180) / Math.PI).toFixed(1)}°`);

export class LocalizePanel {
  /**
   * @param {import('./session.js').Session} session
   * @param {import('./mapview.js').MapView} view
   * @param {import('./doc.js').FootprintDoc} doc
   */
  constructor(session, view, doc) {
    this.session = session;
    this.view = view;
    this.doc = doc;
    this.frames = [];
    this.frame = null;
    /** Uploaded camera images, one slot per rig camera. */
    this.images = [];
    this.current = null; // {result, request, thumbs, label}
    this.previous = null;
    this.shown = 'current';
    this.occupancy = null; // HTMLImageElement of the grid, for the comparison thumbnails

    session.addEventListener('loaded', (e) => this.#onMapLoaded(e.detail.map));
    session.addEventListener('saved', () => this.#renderExcludes());
    // Exclusions are part of the undo history (the advisor's `drop`, a tick here).
    doc.addEventListener('change', (e) => {
      if (e.detail.kind === 'exclude' || e.detail.kind === 'restore') this.#renderExcludes();
    });
    $('loc-frame').addEventListener('change', () => this.#selectFrame($('loc-frame').value));
    $('loc-run').addEventListener('click', () => this.run());
    $('loc-clear-images').addEventListener('click', () => this.#setImages([]));
    $('loc-opacity').addEventListener('input', () => this.#applyOpacity());
    $('loc-rays').addEventListener('change', () => this.#showOnMap());
    $('loc-recognizer').addEventListener('change', () => this.#renderSlots());
    this.#setupDrop();
  }

  get cameras() {
    return this.session.map?.rig?.cameras || [{ name: 'camera 0' }, { name: 'camera 1' }, { name: 'camera 2' }];
  }

  async #onMapLoaded(map) {
    this.current = this.previous = null;
    this.images = [];
    this.occupancy = null;
    if (map.grid) {
      const img = new Image();
      img.src = api.occupancyUrl(map.name);
      img.decode().then(
        () => {
          this.occupancy = img;
          this.#renderCompare();
        },
        () => {},
      );
    }
    $('loc-result').hidden = true;
    $('result-dock').hidden = true;
    $('map-legend').hidden = true;
    this.#error(null);
    this.#renderExcludes();
    this.#renderSlots();
    try {
      this.frames = await api.frames(map.name);
    } catch (e) {
      this.frames = [];
      this.#error(`Could not list the sample frames — ${e instanceof ApiError ? e.describe() : e.message}`);
    }
    const select = $('loc-frame');
    select.replaceChildren(
      el('option', { value: '' }, this.frames.length ? '— none —' : '— no sample frames —'),
      ...this.frames.map((f) => el('option', { value: f.id }, `${f.id}${f.pose ? ' (ground truth known)' : ''}`)),
    );
    this.#selectFrame('');
  }

  #selectFrame(id) {
    this.frame = this.frames.find((f) => f.id === id) || null;
    $('loc-frame').value = this.frame?.id ?? '';
    $('loc-detections').value = this.frame?.detections ? JSON.stringify(this.frame.detections) : '';
    $('loc-use-scan').disabled = !this.frame?.scan;
    this.#renderSlots();
  }

  /** Thumbnail URL per camera: an uploaded image, else the frame's image for it, else null. */
  #thumbs() {
    return this.cameras.map((cam, i) => {
      if (this.images[i]) return this.images[i].url;
      return this.#frameImage(i, cam.name);
    });
  }

  #frameImage(i, name) {
    const f = this.frame;
    if (!f) return null;
    const images = (f.files || []).filter((n) => IMAGE_RE.test(n));
    const stem = (n) => n.replace(IMAGE_RE, '').toLowerCase();
    const wanted = [`image${i}`, `cam${i}`, `camera${i}`, `camera_${i}`, `${i}`, String(name).toLowerCase()];
    const hit = images.find((n) => wanted.includes(stem(n))) || (images.length === this.cameras.length ? images[i] : null);
    return hit ? api.frameFileUrl(this.session.name, f.id, hit) : null;
  }

  // ---- image upload ----------------------------------------------------------------------

  #setupDrop() {
    const zone = $('loc-drop');
    zone.addEventListener('dragover', (e) => {
      e.preventDefault();
      zone.classList.add('over');
    });
    zone.addEventListener('dragleave', () => zone.classList.remove('over'));
    zone.addEventListener('drop', (e) => {
      e.preventDefault();
      zone.classList.remove('over');
      const slot = Number(e.target.closest('[data-slot]')?.dataset.slot ?? 0);
      this.#addFiles([...(e.dataTransfer?.files || [])], slot);
    });
  }

  /** Put files into the slots from `start` on (several files fill consecutive slots by name). */
  #addFiles(files, start) {
    const imgs = files.filter((f) => f.type.startsWith('image/') || IMAGE_RE.test(f.name));
    if (!imgs.length) return;
    imgs.sort((a, b) => a.name.localeCompare(b.name, undefined, { numeric: true }));
    const next = this.images.slice();
    if (imgs.length >= this.cameras.length) start = 0;
    imgs.slice(0, this.cameras.length).forEach((file, k) => {
      const i = (start + k) % this.cameras.length;
      if (next[i]) URL.revokeObjectURL(next[i].url);
      next[i] = { file, url: URL.createObjectURL(file) };
    });
    this.#setImages(next);
  }

  #setImages(images) {
    if (!images.length) for (const im of this.images) if (im) URL.revokeObjectURL(im.url);
    this.images = images;
    this.#renderSlots();
  }

  #renderSlots() {
    const box = $('loc-slots');
    const thumbs = this.#thumbs();
    box.replaceChildren(
      ...this.cameras.map((cam, i) => {
        const input = el('input', { type: 'file', accept: 'image/png,image/jpeg', multiple: true, hidden: true, 'data-testid': `loc-image-${i}` });
        input.addEventListener('change', () => {
          this.#addFiles([...input.files], i);
          input.value = '';
        });
        const img = thumbs[i] ? el('img', { src: thumbs[i], alt: `${cam.name} camera image` }) : el('span', { class: 'placeholder' }, 'no image');
        const slot = el(
          'label',
          { class: `slot${this.images[i] ? ' filled' : ''}`, 'data-slot': i, 'data-testid': `loc-slot-${i}`, title: `Image for camera ${i} (${cam.name}): click or drop` },
          img,
          el('span', { class: 'slot-name' }, `${i} · ${cam.name}`),
          el('span', { class: 'slot-file muted' }, this.images[i]?.file.name ?? (thumbs[i] ? 'frame image' : '')),
          input,
        );
        return slot;
      }),
    );
    const uploaded = this.images.filter(Boolean).length;
    $('loc-clear-images').hidden = uploaded === 0;
    $('loc-drop').dataset.images = String(uploaded);
  }

  #renderExcludes() {
    const box = $('loc-exclude');
    const was = new Set(this.doc.excluded);
    const labels = [...this.doc.labelCounts().keys()];
    box.replaceChildren(
      ...labels.map((l) => {
        const input = el('input', { type: 'checkbox', 'data-testid': 'exclude-checkbox', 'data-label': l, value: l, checked: was.has(l) });
        input.addEventListener('change', () => {
          const ticked = [...document.querySelectorAll('#loc-exclude input:checked')].map((i) => i.value);
          this.doc.setExcluded(ticked);
          this.session.undo.commit();
        });
        return el('label', { class: 'exclude' }, input, ' ', l);
      }),
    );
    this.#renderExcludeCount();
  }

  /** The labels dropped from recognition that this panel offers. */
  #excluded() {
    const offered = new Set([...document.querySelectorAll('#loc-exclude input')].map((i) => i.value));
    return this.doc.excluded.filter((l) => offered.has(l));
  }

  #renderExcludeCount() {
    const n = this.#excluded().length;
    $('loc-exclude-count').textContent = n ? `(${n} excluded)` : '';
  }

  // ---- running ---------------------------------------------------------------------------

  /** The request options (everything except images), or throws a message for the operator. */
  #buildRequest() {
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
    const excluded = this.#excluded();
    if (excluded.length) opts.exclude_labels = excluded;
    const excludeMode = $('loc-exclude-mode').value;
    if (excluded.length && excludeMode !== 'unlabel') opts.exclude_mode = excludeMode;
    const pose = this.frame?.pose;
    if (pose) opts.ground_truth = [pose.x, pose.y, pose.theta];
    // Names the demo frame, so a Rerun recording can show its camera images.
    if (this.frame?.id) opts.frame = this.frame.id;
    // Extents (where in the image each label is) are used when the detections have them.
    if (!$('loc-use-extents').checked) opts.extent = { enabled: false };

    let detections = null;
    if (recognizer === 'replay') {
      const text = $('loc-detections').value.trim();
      if (text) {
        try {
          detections = JSON.parse(text);
        } catch (e) {
          throw new Error(`The recorded detections are not valid JSON: ${e.message}`);
        }
      }
    }
    const scan = $('loc-use-scan').checked && this.frame?.scan ? this.frame.scan : null;
    const recognizes = recognizer === 'ocr' || recognizer === 'openai';
    if (recognizes) opts.recognizer = recognizer;
    if (recognizer === 'openai' && $('loc-vlm-extents').checked) opts.vlm_extents = true;
    // Dropped images win; otherwise a recognizer reads the demo frame's own images.
    const sources = this.cameras.map((cam, i) => this.images[i]?.file ?? (recognizes ? this.#frameImage(i, cam.name) : null));
    const images = sources.filter(Boolean).length;
    if (recognizes && images < this.cameras.length)
      throw new Error(`The ${recognizer} recognizer needs one image per camera: drop ${this.cameras.length} images, or pick a demo frame that has images.`);
    if (recognizer === 'replay' && !detections && !scan)
      throw new Error('Replay needs recorded detections: pick a demo frame or paste detections JSON.');
    return { opts, detections, scan, images, sources, recognizer };
  }

  async run() {
    let req;
    try {
      req = this.#buildRequest();
    } catch (e) {
      this.#error(e.message);
      return;
    }
    this.#error(null);
    const button = $('loc-run');
    const busy = $('loc-busy');
    button.disabled = true;
    busy.hidden = false;
    const started = performance.now();
    const tick = setInterval(() => (busy.textContent = `running… ${((performance.now() - started) / 1000).toFixed(1)} s`), 100);
    const thumbs = this.#thumbs();
    try {
      let result;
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
        result = await api.localizeUpload(this.session.name, fd);
      } else {
        const body = { ...req.opts };
        if (req.detections) body.detections = req.detections;
        if (req.scan) body.scan = req.scan;
        result = await api.localize(this.session.name, body);
      }
      if (this.current) this.previous = this.current;
      this.current = {
        result,
        thumbs,
        frame: this.frame?.id ?? null,
        recognizer: req.recognizer,
        excluded: result.exclude_labels || req.opts.exclude_labels || [],
        excludeMode: result.exclude_mode || 'unlabel',
      };
      this.shown = 'current';
      this.#render();
    } catch (e) {
      let text = e instanceof ApiError ? e.describe() : e.message;
      if (e instanceof ApiError && e.status === 503) text = `The server is busy (${e.describe()}). Try again in a moment.`;
      this.#error(text, e instanceof ApiError ? e.status : 0);
    } finally {
      clearInterval(tick);
      button.disabled = false;
      busy.hidden = true;
      busy.textContent = 'running…';
    }
  }

  #error(text, status = 0) {
    const box = $('loc-error');
    box.hidden = !text;
    box.textContent = text || '';
    box.dataset.status = String(status || '');
  }

  // ---- showing the result ----------------------------------------------------------------

  #render() {
    $('loc-result').hidden = false;
    $('result-dock').hidden = false;
    const run = this.current;
    // Extent rays can be shown when this run used extents.
    const select = $('loc-rays');
    for (const o of select.querySelectorAll('option[data-extents]')) o.hidden = !run.result.extents;
    if (!run.result.extents && select.value.startsWith('extents_')) select.value = 'estimate';
    else if (run.result.extents && select.value === 'estimate') select.value = 'extents_estimate';
    this.#renderSummary(run);
    this.#renderCameras(run);
    this.#renderCompare();
    this.#showOnMap();
  }

  #applyOpacity() {
    const v = Number($('loc-opacity').value);
    $('loc-opacity-value').textContent = `${Math.round(v * 100)}%`;
    this.view.setHeatmapOpacity(v);
  }

  #showOnMap() {
    const run = this.shown === 'previous' && this.previous ? this.previous : this.current;
    if (!run) return;
    this.view.showResult(run.result, $('loc-rays').value);
    this.#applyOpacity();
    const legend = $('map-legend');
    legend.hidden = false;
    const item = (color, text, dashed) =>
      el('div', { class: 'legend-item' }, el('span', { class: `legend-line${dashed ? ' dashed' : ''}`, style: `border-color:${color}` }), text);
    const extentRays = $('loc-rays').value.startsWith('extents_');
    const rayItems = extentRays
      ? [
          item(EXTENT_RAY_COLORS.agree, 'extent ray hits a label where the camera saw it'),
          item(EXTENT_RAY_COLORS.contradict, 'extent ray hits a label the camera saw elsewhere'),
          item(EXTENT_RAY_COLORS.silent, 'says nothing (other label, wall, edge of an extent)', true),
        ]
      : [
          item(RAY_COLORS.match, 'ray hits a recognized label'),
          item(RAY_COLORS.miss, 'ray hits a label not recognized'),
          run.excluded.length ? item(RAY_COLORS.excluded, 'ray hits an excluded label') : null,
          item(RAY_COLORS.none, 'wall / nothing', true),
        ];
    const items = [
      el('div', { class: 'legend-title' }, `showing: ${this.shown === 'previous' && this.previous ? 'previous' : 'current'} run${run.excluded.length ? ` (without ${run.excluded.join(', ')})` : ''}`),
      item(POSE_COLORS.estimate, run.result.refined ? 'estimate (refined)' : 'estimate'),
      run.result.refined ? item(POSE_COLORS.global, 'global step, before refinement') : null,
      item(run.result.ambiguous ? UNCERTAINTY_COLORS.ambiguous : UNCERTAINTY_COLORS.ellipse, `3-σ uncertainty ellipse${run.result.ambiguous ? ' (ambiguous)' : ''}`, run.result.ambiguous),
      (run.result.modes || []).length > 1 ? item(UNCERTAINTY_COLORS.mode, 'modes among the best hypotheses (share)') : null,
      run.result.ground_truth ? item(POSE_COLORS.ground_truth, 'ground truth') : null,
      ...rayItems,
      el('div', { class: 'legend-heat' }, el('span', { class: 'ramp' }), 'heatmap: likelihood (max over θ), low → high'),
    ];
    legend.replaceChildren(...items.filter(Boolean));
  }

  #renderSummary(run) {
    const r = run.result;
    const est = answerPose(r);
    const lines = [
      el('div', { class: 'line' }, el('b', {}, `mode ${r.mode}`), ` · ${Number(r.hypotheses).toLocaleString('en')} hypotheses · seed ${r.seed} · ${r.estimate.estimator ?? ''}${run.frame ? ` · ${run.frame}` : ''}`),
      el(
        'div',
        { class: 'line estimate', 'data-testid': 'loc-estimate', 'data-x': est.x, 'data-y': est.y, 'data-theta': est.theta, 'data-refined': r.refined ? 'true' : 'false' },
        el('span', { class: 'dot', style: `background:${POSE_COLORS.estimate}` }),
        `estimate  x ${fmt(est.x)} m, y ${fmt(est.y)} m, θ ${deg(est.theta)}${r.refined ? ' (refined)' : ''}`,
      ),
    ];
    if (r.refined && r.global)
      lines.push(
        el(
          'div',
          { class: 'line muted', 'data-testid': 'loc-global' },
          `global step  x ${fmt(r.global.x)} m, y ${fmt(r.global.y)} m, θ ${deg(r.global.theta)} · moved ${fmt(Math.hypot(r.x - r.global.x, r.y - r.global.y))} m by refinement`,
        ),
      );
    const cov = r.covariance;
    if (cov) {
      const sd = (i) => Math.sqrt(Math.max(0, cov[i][i]));
      lines.push(
        el(
          'div',
          { class: 'line', 'data-testid': 'loc-uncertainty', 'data-sx': sd(0), 'data-sy': sd(1), 'data-st': sd(2) },
          `uncertainty  σx ${fmt(sd(0))} m, σy ${fmt(sd(1))} m, σθ ${deg(sd(2))} · 3-σ ellipse ${fmt(r.ellipse?.semi_major_m, 2)} × ${fmt(r.ellipse?.semi_minor_m, 2)} m`,
        ),
      );
    }
    if ((r.modes || []).length > 0)
      lines.push(
        el(
          'div',
          { class: 'line', 'data-testid': 'loc-modes', 'data-count': r.mode_count },
          `${r.mode_count} mode${r.mode_count === 1 ? '' : 's'} among the best hypotheses: ` +
            r.modes.map((m) => `${Math.round(100 * m.share)}%${m.chosen ? ' (answer)' : ''}`).join(', '),
        ),
      );
    if (r.ambiguous)
      lines.push(
        el(
          'div',
          { class: 'verdict warn', 'data-testid': 'loc-ambiguous' },
          '⚠ ambiguous: another place explains the observation about as well; the ellipse spans those places — do not trust this pose without checking',
        ),
      );
    for (const w of r.warnings || []) lines.push(el('div', { class: 'verdict warn', 'data-testid': 'loc-warning' }, `⚠ ${w}`));
    if (r.ground_truth) {
      const gt = r.ground_truth;
      lines.push(
        el(
          'div',
          { class: 'line', 'data-testid': 'loc-ground-truth' },
          el('span', { class: 'dot', style: `background:${POSE_COLORS.ground_truth}` }),
          `ground truth  x ${fmt(gt.x)}, y ${fmt(gt.y)}, θ ${deg(gt.theta)} → error `,
          el('b', { 'data-testid': 'loc-error-m' }, `${fmt(r.error_m)} m`),
          `, ${deg(r.error_rad)}`,
        ),
      );
    }
    if (r.max_score !== null && r.max_score !== undefined)
      lines.push(
        el(
          'div',
          { class: 'line' },
          `S_max ${r.max_score} (mean ${fmt(r.mean_score, 2)}) · S at estimate ${r.score_at_estimate ?? '—'}` +
            (r.score_at_ground_truth !== null && r.score_at_ground_truth !== undefined ? ` · at ground truth ${r.score_at_ground_truth}` : ''),
        ),
      );
    if (r.extents) {
      const x = r.extents;
      lines.push(
        el(
          'div',
          { class: 'line', 'data-testid': 'loc-extents' },
          `extents: S + E/D max ${fmt(x.max_score, 2)} (mean ${fmt(x.mean_score, 2)}) · E at estimate ${x.extent_score_at_estimate}` +
            (x.extent_score_at_ground_truth !== null && x.extent_score_at_ground_truth !== undefined ? ` · at ground truth ${x.extent_score_at_ground_truth}` : '') +
            ` · τ ${x.params.tolerance_deg}°`,
        ),
      );
    }
    lines.push(
      el('div', { class: 'line' }, `ties ${r.estimate.ties} · spread ${fmt(r.estimate.tie_spread_m)} m / ${deg(r.estimate.tie_spread_rad)}${r.estimate.modes?.length > 1 ? ` · ${r.estimate.modes.length} modes` : ''}`),
    );
    lines.push(
      el(
        'div',
        { class: 'line', 'data-testid': 'loc-excluded' },
        `excluded labels: ${run.excluded.length ? run.excluded.join(', ') : 'none'}${run.excluded.length && run.excludeMode !== 'unlabel' ? ` (footprints ${run.excludeMode}d)` : ''}`,
      ),
    );
    const t = r.timings || {};
    lines.push(el('div', { class: 'line muted' }, `server time ${fmt(t.total_ms, 0)} ms${r.prepare_ms ? ` (map prepared once in ${fmt(r.prepare_ms, 0)} ms)` : ''}`));
    const rec = rerunLink(r.rerun);
    if (rec) lines.push(rec);
    $('loc-summary').replaceChildren(...lines);
  }

  #renderCameras(run) {
    const r = run.result;
    const hasGt = !!r.ground_truth;
    $('loc-cameras').replaceChildren(
      ...(r.cameras || []).map((cam, i) => {
        const recognized = cam.recognized || [];
        const predicted = cam.predicted_at_estimate || [];
        const predictedGt = cam.predicted_at_ground_truth;
        const wrongAtEst = recognized.filter((l) => !predicted.includes(l));
        const wrongAtGt = hasGt && predictedGt ? recognized.filter((l) => !predictedGt.includes(l)) : [];
        const predictedClass = (l) => (recognized.includes(l) ? 'ok' : (cam.excluded || []).includes(l) ? 'excluded' : 'missed');
        const rays = (r.rays?.estimate || []).filter((ray) => ray.camera === i).map((ray) => rayStatus(ray, r.cameras));
        const verdict = wrongAtGt.length
          ? el('div', { class: 'verdict bad', 'data-testid': `camera-${i}-verdict` }, `✗ ${wrongAtGt.join(', ')} cannot be seen from the ground truth: likely misrecognized`)
          : wrongAtEst.length
            ? el('div', { class: 'verdict bad', 'data-testid': `camera-${i}-verdict` }, `✗ ${wrongAtEst.join(', ')} not visible from the estimate`)
            : (cam.unmatched || []).length
              ? el('div', { class: 'verdict warn', 'data-testid': `camera-${i}-verdict` }, `⚠ names not on the map: ${cam.unmatched.join(', ')}`)
              : el('div', { class: 'verdict ok', 'data-testid': `camera-${i}-verdict` }, '✓ consistent with the estimate');
        const thumb = run.thumbs[i]
          ? el('img', { src: run.thumbs[i], alt: `${cam.name} camera image`, 'data-testid': `camera-${i}-thumb` })
          : el('div', { class: 'placeholder', 'data-testid': `camera-${i}-thumb` }, 'no image');
        // Where in the image each label was seen: a band over the thumbnail per extent.
        const extents = r.extents?.reported?.[i] || [];
        const bands = extents.map((x) => {
          const [u0, u1] = x.extent;
          const band = el(
            'div',
            {
              class: 'extent',
              'data-testid': `camera-${i}-extent`,
              'data-label': x.label,
              'data-u0': u0,
              'data-u1': u1,
              title: `${x.label}: [${fmt(u0, 2)}, ${fmt(u1, 2)}] of the image width, bearings ${deg(x.yaw_rad[0])} to ${deg(x.yaw_rad[1])}`,
              style: `left:${(100 * u0).toFixed(2)}%;width:${Math.max(0.5, 100 * (u1 - u0)).toFixed(2)}%;border-color:${labelColor(x.label)};background:${labelColor(x.label, 0.25)}`,
            },
            el('span', {}, x.label),
          );
          // Hovering a band picks out the extent rays that fall in it.
          band.addEventListener('mouseenter', () => this.view.highlightExtent(i, x.label));
          band.addEventListener('mouseleave', () => this.view.highlightExtent(null, null));
          return band;
        });
        return el(
          'div',
          { class: 'camera', 'data-testid': `camera-${i}`, 'data-camera': cam.name, 'data-wrong': wrongAtGt.length || wrongAtEst.length ? 'true' : 'false' },
          el('div', { class: 'thumb' }, thumb, ...bands),
          el(
            'div',
            { class: 'cam-body' },
            el('h3', {}, `${i} · ${cam.name}`, el('span', { class: 'muted ray-count' }, ` ${rays.filter((s) => s === 'match').length}/${rays.length} rays on recognized labels`)),
            el('div', { class: 'kv' }, el('span', { class: 'key' }, 'recognized'),
              chips(recognized, { testid: `camera-${i}-recognized`, classify: (l) => (predicted.includes(l) ? 'ok' : 'bad') })),
            (cam.unmatched || []).length
              ? el('div', { class: 'kv' }, el('span', { class: 'key' }, 'unmatched'), chips(cam.unmatched, { testid: `camera-${i}-unmatched`, classify: () => 'unmatched' }))
              : el('div', { class: 'kv' }, el('span', { class: 'key' }, 'unmatched'), chips([], { testid: `camera-${i}-unmatched`, empty: 'none' })),
            (cam.excluded || []).length
              ? el('div', { class: 'kv' }, el('span', { class: 'key' }, 'excluded'), chips(cam.excluded, { testid: `camera-${i}-excluded`, classify: () => 'excluded' }))
              : null,
            el('div', { class: 'kv' }, el('span', { class: 'key' }, 'map predicts'),
              chips(predicted, { testid: `camera-${i}-predicted`, classify: predictedClass, empty: 'nothing' })),
            hasGt && predictedGt
              ? el('div', { class: 'kv' }, el('span', { class: 'key' }, 'at truth'),
                  chips(predictedGt, { testid: `camera-${i}-predicted-gt`, classify: predictedClass, empty: 'nothing' }))
              : null,
            verdict,
          ),
        );
      }),
    );
  }

  #renderCompare() {
    const box = $('loc-compare');
    if (!this.current || !this.previous) {
      box.hidden = true;
      box.replaceChildren();
      return;
    }
    box.hidden = false;
    const card = (which, run) => {
      const r = run.result;
      const canvas = el('canvas', { 'data-testid': `heatmap-${which}`, width: 240, height: 160 });
      const fig = el(
        'figure',
        { class: `compare-card${this.shown === which ? ' shown' : ''}`, 'data-testid': `compare-${which}`, 'data-excluded': run.excluded.join('|'), title: 'Show this run on the map' },
        canvas,
        el(
          'figcaption',
          {},
          el('b', {}, which === 'current' ? 'this run' : 'previous run'),
          el('div', {}, run.excluded.length ? `without ${run.excluded.join(', ')}` : 'all labels'),
          el('div', { class: 'muted' }, `${r.mode} · est ${fmt(r.x, 2)}, ${fmt(r.y, 2)}, ${deg(r.theta)}`),
          r.error_m !== null && r.error_m !== undefined ? el('div', { class: 'muted' }, `error ${fmt(r.error_m, 2)} m · ties ${r.estimate.ties}`) : el('div', { class: 'muted' }, `ties ${r.estimate.ties}`),
        ),
      );
      fig.addEventListener('click', () => {
        this.shown = which;
        this.#renderCompare();
        this.#showOnMap();
      });
      drawMiniMap(canvas, { grid: this.session.map?.grid, occupancy: this.occupancy, result: r, doc: this.doc });
      return fig;
    };
    box.replaceChildren(
      el('div', { class: 'compare-title' }, 'Compare (click one to show it on the map)'),
      el('div', { class: 'compare-row' }, card('previous', this.previous), card('current', this.current)),
    );
  }
}

/** Draw occupancy + heatmap + footprint outlines + pose arrows of a result into a canvas. */
/** "open in Rerun" for a run recorded by `vlgloc serve --rerun …` (its recording id either
 * way; a link when the server hosts the web viewer, on this page's host). */
function rerunLink(rerun) {
  if (!rerun) return null;
  if (!rerun.recording_id) return el('div', { class: 'line muted', 'data-testid': 'loc-rerun' }, rerun.skipped || 'not recorded');
  const id = el('code', {}, rerun.recording_id);
  const viewer = rerun.web_viewer;
  if (!viewer) return el('div', { class: 'line muted', 'data-testid': 'loc-rerun' }, 'Rerun recording ', id);
  const host = window.location.hostname;
  const grpc = `rerun+http://${host}:${viewer.grpc_port}/proxy`;
  const href = `${window.location.protocol}//${host}:${viewer.web_port}/?url=${encodeURIComponent(grpc)}`;
  return el(
    'div',
    { class: 'line', 'data-testid': 'loc-rerun' },
    el('a', { href, target: '_blank', rel: 'noopener', 'data-testid': 'loc-rerun-link' }, 'open in Rerun'),
    ' · recording ',
    id,
  );
}

function drawMiniMap(canvas, { grid, occupancy, result, doc }) {
  const ext = grid?.extent || result.heatmap?.extent;
  if (!ext) return;
  const [x0, y0, x1, y1] = ext;
  const W = canvas.width;
  const H = Math.max(40, Math.round((W * (y1 - y0)) / (x1 - x0)));
  canvas.height = H;
  const ctx = canvas.getContext('2d');
  const px = (x) => ((x - x0) / (x1 - x0)) * W;
  const py = (y) => ((y1 - y) / (y1 - y0)) * H;
  ctx.fillStyle = '#f3f4f6';
  ctx.fillRect(0, 0, W, H);
  ctx.imageSmoothingEnabled = false;
  if (occupancy) ctx.drawImage(occupancy, 0, 0, W, H);
  ctx.strokeStyle = 'rgba(17,24,39,0.55)';
  ctx.lineWidth = 1;
  for (const f of doc.features()) {
    const g = f.getGeometry();
    const polys = g.getType() === 'Polygon' ? [g.getCoordinates()] : g.getCoordinates();
    for (const poly of polys)
      for (const ring of poly) {
        ctx.beginPath();
        ring.forEach(([x, y], k) => (k ? ctx.lineTo(px(x), py(y)) : ctx.moveTo(px(x), py(y))));
        ctx.stroke();
      }
  }
  const drawPoses = () => {
    const arrow = (pose, color) => {
      if (!pose) return;
      const L = 0.8;
      const tx = pose.x + L * Math.cos(pose.theta);
      const ty = pose.y + L * Math.sin(pose.theta);
      ctx.strokeStyle = '#fff';
      ctx.lineWidth = 4;
      ctx.beginPath();
      ctx.moveTo(px(pose.x), py(pose.y));
      ctx.lineTo(px(tx), py(ty));
      ctx.stroke();
      ctx.strokeStyle = color;
      ctx.lineWidth = 2;
      ctx.stroke();
      ctx.fillStyle = color;
      ctx.beginPath();
      ctx.arc(px(pose.x), py(pose.y), 3.5, 0, 2 * Math.PI);
      ctx.fill();
    };
    arrow(result.ground_truth, POSE_COLORS.ground_truth);
    arrow(answerPose(result), POSE_COLORS.estimate);
  };
  if (result.heatmap?.png) {
    const img = new Image();
    img.onload = () => {
      const [hx0, hy0, hx1, hy1] = result.heatmap.extent;
      ctx.globalAlpha = 0.75;
      ctx.drawImage(img, px(hx0), py(hy1), px(hx1) - px(hx0), py(hy0) - py(hy1));
      ctx.globalAlpha = 1;
      drawPoses();
      canvas.dataset.heatmap = 'drawn';
    };
    img.src = result.heatmap.png;
  } else {
    drawPoses();
    canvas.dataset.heatmap = 'none';
  }
}
