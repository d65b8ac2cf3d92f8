// The vlgloc server's JSON API (src/server/mod.rs documents every route).
// Every failure is an ApiError carrying the HTTP status and the server's problem details
// (application/problem+json: {type, title, status, error, detail, …}).

export class ApiError extends Error {
  /**
   * @param {number} status HTTP status (0 when the server could not be reached)
   * @param {any} body parsed JSON body, if any
   * @param {string} text raw body text
   */
  constructor(status, body, text) {
    const detail = body?.detail || text || (status ? `HTTP ${status}` : 'the server did not answer');
    super(detail);
    this.status = status;
    this.code = body?.error || null;
    this.detail = detail;
    this.body = body;
  }

  /** A one-line description for the operator: "501 no_recognizer: …". */
  describe() {
    const head = this.status ? `${this.status}${this.code ? ' ' + this.code : ''}` : 'network error';
    return `${head}: ${this.detail}`;
  }
}

const TOKEN_KEY = 'vlgloc-edit-token';

function authHeaders() {
  const token = sessionStorage.getItem(TOKEN_KEY);
  return token ? { Authorization: `Bearer ${token}` } : {};
}

async function request(method, url, { json, body, headers = {}, auth = false } = {}) {
  const init = { method, headers: { ...headers, ...(auth ? authHeaders() : {}) } };
  if (json !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(json);
  } else if (body !== undefined) {
    init.body = body;
  }
  let response;
  try {
    response = await fetch(url, init);
  } catch (e) {
    throw new ApiError(0, null, `cannot reach the server (${e.message})`);
  }
  const text = await response.text();
  let data;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = null; // not JSON: the text is the message
  }
  if (response.status === 401 && auth) {
    // A server on a non-loopback address needs the edit token for map changes.
    if (askToken('This server needs a token to change maps (the edit token, or the label-only token):'))
      return request(method, url, { json, body, headers, auth });
  }
  if (!response.ok) throw new ApiError(response.status, data, text);
  return { data, headers: response.headers, status: response.status };
}

const enc = encodeURIComponent;
const mapUrl = (name) => `/api/maps/${enc(name)}`;

/** Ask for a token (edit or label-only) and keep it for this tab; false when cancelled. */
export function askToken(text = 'Token for changing maps (edit, or label-only):') {
  const token = prompt(text);
  if (!token || !token.trim()) return false;
  sessionStorage.setItem(TOKEN_KEY, token.trim());
  window.dispatchEvent(new Event('vlgloc-token'));
  return true;
}

export const api = {
  /** {token_required, label_token, role: 'edit' | 'label' | null} for the stored token. */
  async auth() {
    return (await request('GET', '/api/auth', { headers: authHeaders() })).data;
  },

  async listMaps() {
    return (await request('GET', '/api/maps')).data.maps;
  },

  /** {name, version, footprints, rig, labels, grid, frames, warnings} */
  async getMap(name) {
    return (await request('GET', mapUrl(name))).data;
  },

  occupancyUrl(name) {
    return `${mapUrl(name)}/occupancy.png`;
  },

  /**
   * Save footprints based on `version`. Resolves {version, unchanged, warnings}; a stale
   * version rejects with an ApiError of status 412 whose body has `current_version`.
   */
  async saveFootprints(name, geojsonText, version) {
    const { data } = await request('PUT', `${mapUrl(name)}/footprints`, {
      body: geojsonText,
      headers: { 'Content-Type': 'application/geo+json', 'If-Match': `"${version}"` },
      auth: true,
    });
    return data;
  },

  /**
   * Import a store plan (the CSV file or text) into map `name`: `merge` replaces only the
   * plan's fixtures, `dryRun` computes the changes and writes nothing, `basedOn` is the
   * version the import replaces (If-Match; needed unless a dry run — send a dry run's
   * `based_on` to import exactly what it showed). Resolves the server's PlanSummary
   * ({fixtures, plan_footprints, based_on, version, written, added, replaced, unchanged,
   * removed, kept, warnings, …}); a bad row rejects with a 422 naming its line and column.
   */
  async importPlan(name, csv, { merge = false, dryRun = false, basedOn = null } = {}) {
    const query = new URLSearchParams({ merge: String(merge), dry_run: String(dryRun) });
    const headers = { 'Content-Type': 'text/csv' };
    if (basedOn) headers['If-Match'] = `"${basedOn}"`;
    return (await request('POST', `${mapUrl(name)}/plan?${query}`, { body: csv, headers, auth: true })).data;
  },

  backdropUrl(name) {
    return `${mapUrl(name)}/backdrop`;
  },

  /** Upload a PNG/JPEG floor plan; resolves {backdrop}. */
  async putBackdrop(name, file) {
    return (await request('PUT', `${mapUrl(name)}/backdrop`, { body: file, headers: { 'Content-Type': file.type || 'application/octet-stream' }, auth: true })).data;
  },

  async alignBackdrop(name, pairs, opacity) {
    return (await request('PUT', `${mapUrl(name)}/backdrop/alignment`, { json: { pairs, opacity }, auth: true })).data;
  },

  async deleteBackdrop(name) {
    return (await request('DELETE', `${mapUrl(name)}/backdrop`, { auth: true })).data;
  },

  async history(name) {
    return (await request('GET', `${mapUrl(name)}/history`)).data;
  },

  /** Restore `version`, based on the current version `basedOn` (If-Match, required). */
  async restore(name, version, basedOn) {
    const headers = { 'If-Match': `"${basedOn}"` };
    return (await request('POST', `${mapUrl(name)}/history/${enc(version)}/restore`, { headers, auth: true })).data;
  },

  async frames(name) {
    return (await request('GET', `${mapUrl(name)}/frames`)).data.frames;
  },

  frameFileUrl(name, frame, file) {
    return `${mapUrl(name)}/frames/${enc(frame)}/files/${enc(file)}`;
  },

  /** JSON localization request (see LocalizeRequest in src/server/api.rs). */
  async localize(name, body) {
    return (await request('POST', `${mapUrl(name)}/localize`, { json: body })).data;
  },

  /**
   * The map advisor on the saved map or, with `footprints`, on unsaved ones
   * (src/server/advise.rs), as it goes (`"progress": true`: one JSON line per band of the layer and per
   * candidate edit, then the answer): `onProgress` hears each progress line; aborting
   * `signal` stops the advice on the server. Resolves to the answer.
   */
  async adviseStreaming(name, body, onProgress, signal) {
    let response;
    try {
      response = await fetch(`${mapUrl(name)}/advise`, {
        method: 'POST',
        headers: { 'Content-Type': 'application/json' },
        body: JSON.stringify({ ...body, progress: true }),
        signal,
      });
    } catch (e) {
      if (e.name === 'AbortError') throw e;
      throw new ApiError(0, null, `cannot reach the server (${e.message})`);
    }
    if (!response.ok) {
      const text = await response.text();
      let data = null;
      try {
        data = JSON.parse(text);
      } catch {
        // not JSON: the text is the message
      }
      throw new ApiError(response.status, data, text);
    }
    const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
    let buffered = '';
    for (;;) {
      const { value, done } = await reader.read();
      if (value) buffered += value;
      let nl;
      while ((nl = buffered.indexOf('\n')) >= 0) {
        const line = JSON.parse(buffered.slice(0, nl));
        buffered = buffered.slice(nl + 1);
        if (line.progress) onProgress(line.progress);
        else if (line.answer) return line.answer;
        else if (line.error) throw new ApiError(line.error.status, line.error, line.error.detail);
      }
      if (done) throw new ApiError(0, null, 'the advice stream ended without an answer');
    }
  },

  /** The map's recorded drives: [{name, frames, has_odometry, …}]. */
  async drives(name) {
    return (await request('GET', `${mapUrl(name)}/drives`)).data.drives;
  },

  /** One drive with its frames [{id, t, odometry, detections, scan, ground_truth}]. */
  async drive(name, drive) {
    return (await request('GET', `${mapUrl(name)}/drives/${enc(drive)}`)).data;
  },

  /** Open a tracking session (src/server/sessions.rs): {id, method, particles, expires_after_s}. */
  async createSession(name, body) {
    return (await request('POST', `${mapUrl(name)}/sessions`, { json: body })).data;
  },

  /** One frame of a tracking session: the estimate, covariance, particle sample. */
  async sessionFrame(name, id, body) {
    return (await request('POST', `${mapUrl(name)}/sessions/${enc(id)}/frames`, { json: body })).data;
  },

  async deleteSession(name, id) {
    return (await request('DELETE', `${mapUrl(name)}/sessions/${enc(id)}`)).status;
  },

  sessionUrl(name, id) {
    return `${mapUrl(name)}/sessions/${enc(id)}`;
  },

  /** Multipart upload: image0..2 files plus optional detections / scan / options parts. */
  async localizeUpload(name, formData) {
    return (await request('POST', `${mapUrl(name)}/localize`, { body: formData })).data;
  },
};
