// The Track panel: replay a recorded drive (a dataset in the map's drives/) or the map's
// sample frames in order as a tracking session on the server — Play, Pause, Step, Reset —
// and watch the particle filter: the particles (a subsample) over the map, the estimate's
// trail against the ground truth's, the 3-σ ellipse, and a status line. The filter starts
// anywhere on the map (global localization), at the first frame's ground truth, or at a
// pose placed on the map (press and drag, as RViz's "2D Pose Estimate"), with nav2's
// initial covariance. The session is opened on the first step and deleted on Reset, on a
// change of source, method or start, on another map, and when the page goes away.

import { api, ApiError } from '../api.js';
import { $, el } from '../util/dom.js';
import { fixed } from '../util/format.js';

/** Particles drawn per frame. */
const PARTICLES_SHOWN = 1000;
/** Pause between frames while playing, ms. */
const PLAY_DELAY_MS = 250;

const fmt = (v, d = 2) => fixed(v, d);
/** "0.50 m, 0.50 m, 15°": the σ's of a 3×3 covariance over (x, y, θ). */
const startSigmas = (c) => `${fmt(Math.sqrt(c[0][0]))} m, ${fmt(Math.sqrt(c[1][1]))} m, ${fmt((Math.sqrt(c[2][2]) * 180) / Math.PI, 0)}°`;

export class TrackPanel {
  /**
   * @param {import('../model/map_document.js').MapDocument} mapDocument
   * @param {import('../map/view.js').MapView} view
   */
  constructor(mapDocument, view) {
    this.mapDocument = mapDocument;
    this.view = view;
    this.sources = []; // [{value, label}]
    this.frames = []; // the chosen source's frames, as frame requests
    this.sampleFrames = [];
    this.id = null; // the server's session id
    this.index = 0;
    this.playing = false;
    this.busy = false;
    this.trail = [];
    this.truth = [];
    this.last = null;
    /** The pose placed on the map for the `placed` start, or null. */
    this.placed = null;
    /** The pose and covariance the open session started around (the server's echo), or null. */
    this.started = null;

    mapDocument.addEventListener('loaded', (e) => this.#onMapLoaded(e.detail.map));
    $('track-source').addEventListener('change', () => this.#load());
    $('track-method').addEventListener('change', () => this.reset());
    $('track-particles').addEventListener('change', () => this.reset());
    $('track-vision').addEventListener('change', () => this.reset());
    $('track-start').addEventListener('change', () => this.#onStartChosen());
    $('track-place').addEventListener('click', () => this.#place());
    $('track-play').addEventListener('click', () => this.play());
    $('track-pause').addEventListener('click', () => this.pause());
    $('track-step').addEventListener('click', () => this.step());
    $('track-reset').addEventListener('click', () => this.reset());
    // Leaving the page closes the session (keepalive lets the request outlive the page).
    window.addEventListener('pagehide', () => {
      if (this.id) fetch(api.sessionUrl(this.mapDocument.name, this.id), { method: 'DELETE', keepalive: true }).catch(() => {});
    });
  }

  async #onMapLoaded(map) {
    this.placed = null; // a pose on another map
    this.view.cancelPick();
    await this.reset();
    let drives;
    try {
      drives = await api.drives(map.name);
    } catch {
      drives = [];
    }
    try {
      this.sampleFrames = await api.frames(map.name);
    } catch {
      this.sampleFrames = [];
    }
    this.sources = [
      ...drives.filter((d) => !d.error).map((d) => ({ value: `drive:${d.name}`, label: `drive ${d.name} (${d.frames} frames${d.has_odometry ? ', odometry' : ''})` })),
      ...(this.sampleFrames.length ? [{ value: 'frames', label: `sample frames in order (${this.sampleFrames.length}, no odometry)` }] : []),
    ];
    $('track-source').replaceChildren(
      ...(this.sources.length ? this.sources.map((s) => el('option', { value: s.value }, s.label)) : [el('option', { value: '' }, '— no drives or frames —')]),
    );
    // Vision needs footprints, the scan needs the grid: offer what the map allows.
    const grid = !!map.grid;
    for (const o of $('track-method').options) o.disabled = !grid && o.value !== 'vo';
    $('track-method').value = grid ? 'vs' : 'vo';
    await this.#load();
  }

  /** Load the chosen source's frames (and start over). */
  async #load() {
    await this.reset();
    const value = $('track-source').value;
    this.frames = [];
    // The drive's declared odometry noise (a simulated drive knows its own); null: the
    // server's default (nav2's).
    this.motionNoise = null;
    try {
      if (value.startsWith('drive:')) {
        const d = await api.drive(this.mapDocument.name, value.slice('drive:'.length));
        this.frames = d.frames.map((f) => ({ id: f.id, t: f.t, odometry: f.odometry, detections: f.detections, scan: f.scan, ground_truth: f.ground_truth }));
        this.motionNoise = d.odometry_noise ?? null;
      } else if (value === 'frames') {
        // No odometry: the server predicts with inflated noise and says so.
        this.frames = this.sampleFrames.map((f, i) => ({ id: f.id, t: i, detections: f.detections, scan: f.scan, ground_truth: f.pose }));
      }
    } catch (e) {
      this.#error(`Could not load ${value} — ${e instanceof ApiError ? e.describe() : e.message}`);
    }
    // A start at the ground truth needs the first frame to have one.
    const truth = $('track-start').querySelector('option[value=truth]');
    truth.disabled = !this.frames[0]?.ground_truth;
    if (truth.disabled && $('track-start').value === 'truth') $('track-start').value = 'global';
    this.#drawStart();
    this.#render();
  }

  /** The pose the chosen start puts the filter around, or null (global, or not placed yet). */
  #startPose() {
    switch ($('track-start').value) {
      case 'truth':
        return this.frames[0]?.ground_truth ?? null;
      case 'placed':
        return this.placed;
      default:
        return null;
    }
  }

  async #onStartChosen() {
    if ($('track-start').value === 'placed') return this.#place();
    this.view.cancelPick();
    await this.reset();
  }

  /** Place the start on the map (press at the position, drag toward the heading). */
  async #place() {
    await this.reset();
    this.placing = true;
    this.#render();
    const pose = await this.view.pickPose();
    this.placing = false;
    if (pose) this.placed = pose;
    this.#drawStart();
    this.#render();
  }

  /** The start's arrow, before the first frame (the replay draws it after). */
  #drawStart() {
    const start = this.#startPose();
    if (start) this.view.showTrack({ start });
  }

  async play() {
    if (this.playing) return;
    this.playing = true;
    this.#render();
    while (this.playing && this.index < this.frames.length) {
      const ok = await this.step();
      if (!ok) break;
      if (this.playing) await new Promise((r) => setTimeout(r, PLAY_DELAY_MS));
    }
    this.playing = false;
    this.#render();
  }

  pause() {
    this.playing = false;
    this.#render();
  }

  /** Send the next frame; false when there is none or it failed. */
  async step() {
    if (this.busy || this.index >= this.frames.length) return false;
    this.busy = true;
    this.#error(null);
    this.#render();
    try {
      if (!this.id) {
        const start = this.#startPose();
        if ($('track-start').value !== 'global' && !start) throw new Error('Place the start on the map first: press at the robot\'s position and drag toward its heading');
        const created = await api.createSession(this.mapDocument.name, {
          ...(start ? { start: { pose: { x: start.x, y: start.y, theta: start.theta } } } : {}),
          method: $('track-method').value,
          particles: Number($('track-particles').value),
          ...(this.motionNoise ? { motion_noise: this.motionNoise } : {}),
          ...($('track-vision').value && !$('track-vision').disabled ? { vision_likelihood: $('track-vision').value } : {}),
        });
        this.id = created.id;
        this.noise = created.motion_noise;
        this.temperature = created.detection_temperature;
        this.started = created.start ?? null;
        $('track-panel').dataset.session = this.id;
      }
      const frame = this.frames[this.index];
      // `seq`, the frame's index in the session: a request repeated after a lost answer is
      // answered again by the server, not applied twice.
      const r = await api.sessionFrame(this.mapDocument.name, this.id, { ...frame, seq: this.index, particles_max: PARTICLES_SHOWN });
      this.index += 1;
      this.last = r;
      this.trail.push([r.x, r.y]);
      if (r.ground_truth) this.truth.push([r.ground_truth.x, r.ground_truth.y]);
      this.view.showTrack({ particles: r.particle_sample, trail: this.trail, truth: this.truth, step: r, start: this.started?.pose });
      return true;
    } catch (e) {
      this.playing = false;
      const gone = e instanceof ApiError && e.status === 404 && /^session_/.test(e.code || '');
      if (gone) this.id = null;
      this.#error(`${gone ? 'The session is gone — ' : ''}${e instanceof ApiError ? e.describe() : e.message}${gone ? ' (Reset to start again)' : ''}`);
      return false;
    } finally {
      this.busy = false;
      this.#render();
    }
  }

  /** Stop, close the server's session, clear the drawing. */
  async reset() {
    this.playing = false;
    const id = this.id;
    this.id = null;
    delete $('track-panel').dataset.session;
    this.index = 0;
    this.trail = [];
    this.truth = [];
    this.last = null;
    this.started = null;
    this.view.clearTrack();
    this.#drawStart();
    this.#error(null);
    this.#render();
    if (id) await api.deleteSession(this.mapDocument.name, id).catch(() => {});
  }

  #error(text) {
    $('track-error').hidden = !text;
    $('track-error').textContent = text || '';
  }

  #render() {
    const n = this.frames.length;
    const done = this.index >= n;
    $('track-play').disabled = this.playing || done || !n || !!this.placing;
    $('track-pause').disabled = !this.playing;
    $('track-step').disabled = this.playing || this.busy || done || !n || !!this.placing;
    $('track-reset').disabled = !this.index && !this.id;
    // The scan alone has no vision term to weigh.
    $('track-vision').disabled = $('track-method').value === 'mcl';
    const placing = $('track-start').value === 'placed';
    $('track-place').hidden = !placing;
    $('track-place').disabled = !!this.placing || this.playing || this.busy;
    const hint = $('track-start-hint');
    hint.hidden = !placing;
    hint.dataset.placing = String(!!this.placing);
    hint.textContent = this.placing
      ? "Press on the map at the robot's position and drag toward its heading (Esc, or another start, cancels)."
      : this.placed
        ? `Start placed at (${fmt(this.placed.x)}, ${fmt(this.placed.y)}) m, heading ${fmt((this.placed.theta * 180) / Math.PI, 0)}°.`
        : 'No start placed yet.';
    const status = $('track-status');
    const r = this.last;
    status.dataset.frame = String(this.index);
    status.dataset.frames = String(n);
    status.dataset.playing = String(this.playing);
    if (!r) {
      status.textContent = n ? `frame 0/${n} · press Play or Step` : 'nothing to replay on this map';
      delete status.dataset.error;
      delete status.dataset.converged;
      $('track-warnings').replaceChildren();
      return;
    }
    status.dataset.error = r.error_m ?? '';
    status.dataset.converged = String(r.converged);
    status.replaceChildren(
      el('strong', {}, `frame ${this.index}/${n}`),
      ` · error ${fmt(r.error_m)} m, ${fmt(r.error_rad === undefined ? undefined : (r.error_rad * 180) / Math.PI, 1)}° · ${r.particles.toLocaleString('en')} particles · ${r.mode_count} modes · `,
      el('span', { class: r.converged ? 'ok' : 'muted', id: 'track-converged' }, r.converged ? 'converged' : `not converged${notConvergedWhy(r)}`),
      ` · ${fmt(r.time_ms, 0)} ms`,
      this.started ? el('span', { class: 'muted', id: 'track-started' }, ` · started around (${fmt(this.started.pose.x)}, ${fmt(this.started.pose.y)}) m, σ ${startSigmas(this.started.covariance)}`) : '',
      // A lost filter (AMCL's w_fast below w_slow) injects global hypotheses: say so, and
      // whether they were drawn by this frame's likelihood (sensor resetting) or uniformly.
      r.injected > 0
        ? el('span', { class: 'warn', id: 'track-injected' }, ` · lost: ${r.injected.toLocaleString('en')} global hypotheses injected${r.proposals ? `, drawn by this frame's likelihood from ${r.proposals.toLocaleString('en')}` : ', drawn uniformly'}`)
        : '',
      r.vision_likelihood
        ? el('span', { class: 'muted', id: 'track-vision-used' }, ` · vision: ${r.vision_likelihood === 'detection' ? `camera model (detection${this.temperature ? `, log L ÷ ${this.temperature}` : ''})` : "the paper's score S"}${r.extents ? ' with extents' : ''}`)
        : '',
      this.noise ? el('span', { class: 'muted', id: 'track-noise' }, ` · odometry noise α1–α4 ${[this.noise.rot_from_rot, this.noise.rot_from_trans, this.noise.trans_from_trans, this.noise.trans_from_rot].join(', ')}${this.motionNoise ? " (the drive's)" : " (nav2's defaults)"}`) : '',
    );
    $('track-warnings').replaceChildren(...(r.warnings || []).map((w) => el('li', {}, w)));
  }
}

/** Why a frame is not converged, from the session's answer (docs/guide/tracking.md). */
function notConvergedWhy(r) {
  if (r.split) return ': the weight is split with another place';
  if (r.steady_frames !== undefined) return ` (the answer has followed the odometry for ${r.steady_frames} frame${r.steady_frames === 1 ? '' : 's'})`;
  return '';
}
