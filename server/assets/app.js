// aerosph dashboard. Plain JavaScript, no build step, no dependencies.
// It talks only to this origin's JSON API (/v1/...) and its SSE streams.
// SSE is read with fetch() rather than EventSource so that a client token
// can be sent in the Authorization header (EventSource cannot send headers).
'use strict';

(() => {
  const TOKEN_KEY = 'aerosph.client_token';
  const TERMINAL = new Set(['succeeded', 'failed', 'cancelled']);
  const $ = (id) => document.getElementById(id);

  // ---------- helpers ----------
  function token() {
    try { return localStorage.getItem(TOKEN_KEY) || ''; } catch (_) { return ''; }
  }

  function headers(extra) {
    const h = Object.assign({}, extra || {});
    const t = token();
    if (t) h['Authorization'] = 'Bearer ' + t;
    return h;
  }

  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === null || v === undefined || v === false) continue;
      if (k === 'class') e.className = v;
      else if (k === 'text') e.textContent = v;
      else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
      else e.setAttribute(k, v === true ? '' : String(v));
    }
    for (const c of children) {
      if (c === null || c === undefined) continue;
      e.append(c instanceof Node ? c : document.createTextNode(String(c)));
    }
    return e;
  }

  function svgEl(tag, attrs) {
    const e = document.createElementNS('http://www.w3.org/2000/svg', tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === 'text') e.textContent = v; else e.setAttribute(k, String(v));
    }
    return e;
  }

  function fmtDuration(s) {
    if (s === null || s === undefined || !isFinite(s)) return '—';
    s = Math.max(0, Math.round(s));
    if (s < 60) return s + ' s';
    const m = Math.floor(s / 60), sec = s % 60;
    if (m < 60) return m + ' min ' + String(sec).padStart(2, '0') + ' s';
    const h = Math.floor(m / 60);
    return h + ' h ' + String(m % 60).padStart(2, '0') + ' min';
  }

  function fmtNumber(v, digits) {
    if (v === null || v === undefined || !isFinite(v)) return '—';
    return Number(v).toLocaleString(undefined, { maximumFractionDigits: digits, minimumFractionDigits: 0 });
  }

  function fmtBytes(b) {
    if (!isFinite(b)) return '—';
    const units = ['B', 'KiB', 'MiB', 'GiB', 'TiB'];
    let i = 0;
    while (b >= 1024 && i < units.length - 1) { b /= 1024; i++; }
    return (i === 0 ? b : b.toFixed(1)) + ' ' + units[i];
  }

  function fmtTime(iso) {
    if (!iso) return '—';
    const d = new Date(iso);
    if (isNaN(d)) return iso;
    return d.toLocaleString(undefined, { year: 'numeric', month: 'short', day: '2-digit',
      hour: '2-digit', minute: '2-digit', second: '2-digit' });
  }

  function artifactUrl(jobId, name) {
    return '/v1/jobs/' + encodeURIComponent(jobId) + '/artifacts/' +
      name.split('/').map(encodeURIComponent).join('/');
  }

  class ApiError extends Error {
    constructor(status, body) {
      const detail = body && body.error ? body.error : null;
      super(detail ? detail.message : ('HTTP ' + status));
      this.status = status;
      this.code = detail ? detail.code : 'http_' + status;
      this.details = detail ? detail.details : null;
    }
  }

  function showBanner(text) {
    const b = $('banner');
    if (!text) { b.hidden = true; b.textContent = ''; return; }
    b.textContent = text;
    b.hidden = false;
  }

  function authHint(err) {
    if (err instanceof ApiError && (err.status === 401 || err.status === 403)) {
      showBanner('The server needs a client token (' + err.message + '). Enter it at the top right and press Save.');
      return true;
    }
    return false;
  }

  async function api(method, path, body, extraHeaders) {
    const init = { method, headers: headers(extraHeaders) };
    if (body instanceof Blob) {
      init.body = body;
      init.headers['Content-Type'] = 'application/octet-stream';
    } else if (body !== undefined) {
      init.body = JSON.stringify(body);
      init.headers['Content-Type'] = 'application/json';
    }
    const res = await fetch(path, init);
    const text = await res.text();
    let json = null;
    if (text) { try { json = JSON.parse(text); } catch (_) { json = null; } }
    if (!res.ok) {
      const err = new ApiError(res.status, json);
      authHint(err);
      throw err;
    }
    return json;
  }

  // ---------- SSE over fetch ----------
  // Calls handlers[event](data, id); resumes with Last-Event-ID after a drop;
  // stops for good after a terminal state event or close().
  function subscribe(jobId, handlers) {
    const ctl = { closed: false, abort: null, lastId: null, timer: null };
    let backoff = 1000;

    function dispatch(block) {
      let event = 'message', data = [], id = null;
      for (const raw of block.split(/\r?\n/)) {
        if (!raw || raw.startsWith(':')) continue;
        const i = raw.indexOf(':');
        const field = i < 0 ? raw : raw.slice(0, i);
        let value = i < 0 ? '' : raw.slice(i + 1);
        if (value.startsWith(' ')) value = value.slice(1);
        if (field === 'event') event = value;
        else if (field === 'data') data.push(value);
        else if (field === 'id') id = value;
      }
      if (id !== null) ctl.lastId = id;
      if (!data.length) return;
      let parsed;
      try { parsed = JSON.parse(data.join('\n')); } catch (_) { return; }
      const h = handlers[event];
      if (h) h(parsed, id);
      if (event === 'state' && parsed && TERMINAL.has(parsed.state)) ctl.closed = true;
    }

    async function run() {
      while (!ctl.closed) {
        const abort = new AbortController();
        ctl.abort = abort;
        const h = headers({ 'Accept': 'text/event-stream' });
        if (ctl.lastId !== null) h['Last-Event-ID'] = ctl.lastId;
        try {
          const res = await fetch('/v1/jobs/' + encodeURIComponent(jobId) + '/events',
            { headers: h, signal: abort.signal, cache: 'no-store' });
          if (!res.ok) {
            const err = new ApiError(res.status, await res.json().catch(() => null));
            authHint(err);
            if (res.status === 404 || res.status === 401 || res.status === 403) return;
            throw err;
          }
          backoff = 1000;
          const reader = res.body.getReader();
          const decoder = new TextDecoder();
          let buf = '';
          for (;;) {
            const { value, done } = await reader.read();
            if (done) break;
            buf += decoder.decode(value, { stream: true });
            let m;
            while ((m = buf.match(/\r?\n\r?\n/))) {
              const block = buf.slice(0, m.index);
              buf = buf.slice(m.index + m[0].length);
              dispatch(block);
            }
            if (ctl.closed) { abort.abort(); break; }
          }
        } catch (e) {
          if (ctl.closed) return;
        }
        if (ctl.closed) return;
        // The stream ended without a terminal state: reconnect and resume.
        await new Promise((r) => { ctl.timer = setTimeout(r, backoff); });
        backoff = Math.min(backoff * 2, 15000);
      }
    }
    run();
    return {
      close() {
        ctl.closed = true;
        if (ctl.abort) ctl.abort.abort();
        if (ctl.timer) clearTimeout(ctl.timer);
      },
    };
  }

  // ---------- models by id (names instead of UUIDs) ----------
  const models = { byId: new Map(), loading: null, error: null };

  // The live models, fetched once and again when `fresh` (a new upload).
  function loadModelNames(fresh) {
    if (!models.loading || fresh) {
      models.loading = api('GET', '/v1/models').then((res) => {
        const items = Array.isArray(res) ? res : (res.models || []);
        models.byId = new Map(items.map((m) => [m.id, m]));
        models.error = null;
        return models.byId;
      }).catch((e) => { models.loading = null; models.error = e; return models.byId; });
    }
    return models.loading;
  }

  function shortId(id) {
    return id ? id.slice(0, 8) + '…' : '—';
  }

  function modelName(id) {
    const m = models.byId.get(id);
    return m ? m.name : 'model ' + shortId(id);
  }

  // ---------- the one ETA (jobs list and job page) ----------
  // Wall time since the job started, scaled by the share of simulated time
  // still to go. The worker's own progress.eta_s rates only its last half
  // second and swings several-fold when that half second wrote a snapshot,
  // so two views holding heartbeats a few seconds apart disagreed.
  function etaSeconds(job, nowMs) {
    if (!job || job.state !== 'running' || !job.started_at) return null;
    const f = Number((job.progress || {}).fraction);
    if (!(f > 0)) return null;
    if (f >= 1) return 0;
    const elapsed = ((nowMs || Date.now()) - new Date(job.started_at).getTime()) / 1000;
    return elapsed > 0 ? elapsed * (1 - f) / f : null;
  }

  function etaText(job) {
    if (job.state === 'queued') return 'waiting';
    const s = etaSeconds(job);
    return s === null ? '—' : fmtDuration(s);
  }

  // ---------- shared widgets ----------
  function stateBadge(state) {
    return el('span', { class: 'state ' + state, text: state });
  }

  function setProgress(box, job, progress) {
    const p = progress || {};
    let frac = isFinite(p.fraction) ? p.fraction : 0;
    if (job && job.state === 'succeeded') frac = 1;
    const pct = Math.max(0, Math.min(100, frac * 100));
    box.querySelector('.bar').style.width = pct.toFixed(1) + '%';
    box.querySelector('.label').textContent = pct.toFixed(pct < 10 ? 1 : 0) + ' %';
    box.setAttribute('aria-valuenow', pct.toFixed(1));
    box.dataset.fraction = String(frac);
    box.classList.toggle('done', !!job && job.state === 'succeeded');
    box.classList.toggle('failed', !!job && (job.state === 'failed' || job.state === 'cancelled'));
  }

  function progressBox(label) {
    return el('div', { class: 'progress', role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100,
      'aria-valuenow': 0, 'aria-label': label },
    el('div', { class: 'bar' }), el('span', { class: 'label', text: '0 %' }));
  }

  // ---------- jobs list ----------
  const list = { subs: new Map(), rows: new Map(), cursor: null, timer: null };

  function closeListSubs() {
    for (const s of list.subs.values()) s.close();
    list.subs.clear();
  }

  // A job by its name; an unnamed one by its model and wind.
  function jobLabel(job) {
    const s = job.scenario || {};
    if (s.name) return s.name;
    const w = s.wind || {};
    return modelName(job.model_id) + ', ' + fmtNumber(w.speed_m_s, 1) + ' m/s from ' + fmtNumber(w.direction_deg, 0) + '°';
  }

  function renderRow(job) {
    const tr = el('tr', { 'data-job-id': job.id },
      el('td', {}, el('a', { href: '#/jobs/' + job.id, text: jobLabel(job) })),
      el('td', { class: 'c-model', text: modelName(job.model_id), title: 'model ' + job.model_id }),
      el('td', { class: 'c-state' }, stateBadge(job.state)),
      el('td', { class: 'c-progress' }, progressBox('Progress of ' + jobLabel(job))),
      el('td', { class: 'num c-rate' }),
      el('td', { class: 'num c-eta' }),
      el('td', { class: 'c-created', text: fmtTime(job.created_at) }));
    const row = { tr, job };
    updateRow(row);
    return row;
  }

  function updateRow(row) {
    const { job, tr } = row;
    const p = job.progress || {};
    tr.querySelector('.c-state').replaceChildren(stateBadge(job.state));
    setProgress(tr.querySelector('.progress'), job, p);
    const running = job.state === 'running';
    tr.querySelector('.c-rate').textContent = running || p.steps_per_s ? fmtNumber(p.steps_per_s, 1) : '—';
    tr.querySelector('.c-eta').textContent = etaText(job);
  }

  function watchRow(row) {
    const id = row.job.id;
    if (TERMINAL.has(row.job.state) || list.subs.has(id)) return;
    list.subs.set(id, subscribe(id, {
      progress(p) {
        row.job.progress = p;
        if (row.job.state === 'queued') row.job.state = 'running';
        updateRow(row);
      },
      state(s) {
        row.job.state = s.state;
        if (s.state === 'running' && !row.job.started_at) row.job.started_at = s.at;
        updateRow(row);
        if (TERMINAL.has(s.state)) {
          list.subs.delete(id);
          // Pick up the final progress and summary.
          api('GET', '/v1/jobs/' + id).then((j) => { row.job = j; updateRow(row); }).catch(() => {});
        }
      },
    }));
  }

  // Browsers allow about six HTTP/1.1 connections per host: keep most of
  // them free for the API, and poll the jobs beyond this many instead.
  const MAX_LIST_STREAMS = 4;

  async function loadJobs(append) {
    const state = $('filter-state').value;
    const q = new URLSearchParams({ limit: '50' });
    if (state) q.set('state', state);
    if (append && list.cursor) q.set('cursor', list.cursor);
    let page;
    try {
      [page] = await Promise.all([api('GET', '/v1/jobs?' + q.toString()), loadModelNames(true)]);
    } catch (e) {
      if (!authHint(e)) showBanner('Could not load jobs: ' + e.message);
      return;
    }
    showBanner('');
    const jobs = Array.isArray(page) ? page : (page.jobs || []);
    list.cursor = page.next_cursor || null;
    const next = append ? new Map(list.rows) : new Map();
    for (const job of jobs) {
      let row = list.rows.get(job.id);
      if (row) {
        row.job = job;
        updateRow(row);
      } else {
        row = renderRow(job);
      }
      next.set(job.id, row);
    }
    for (const [id, sub] of list.subs) {
      if (!next.has(id)) { sub.close(); list.subs.delete(id); }
    }
    list.rows = next;
    $('jobs-body').replaceChildren(...[...next.values()].map((r) => r.tr));
    let unwatched = 0;
    for (const row of next.values()) {
      if (TERMINAL.has(row.job.state)) continue;
      if (list.subs.has(row.job.id)) continue;
      if (list.subs.size < MAX_LIST_STREAMS) watchRow(row); else unwatched++;
    }
    $('jobs-empty').hidden = list.rows.size > 0;
    $('jobs-more').hidden = !list.cursor;
    scheduleListRefresh(unwatched > 0 ? 3000 : 20000);
  }

  function scheduleListRefresh(ms) {
    if (list.timer) clearTimeout(list.timer);
    // New jobs submitted elsewhere show up without a reload.
    list.timer = setTimeout(() => {
      list.timer = null;
      if ($('view-jobs').hidden) return;
      if (document.hidden) scheduleListRefresh(ms); else loadJobs(false);
    }, ms);
  }

  // ---------- job page ----------
  const page = { id: null, job: null, sub: null, summary: null, zones: null, history: [], artifacts: new Map(), shownSlices: new Map(), blobUrls: [] };

  function closeJobPage() {
    if (page.sub) page.sub.close();
    for (const u of page.blobUrls) URL.revokeObjectURL(u);
    Object.assign(page, { id: null, job: null, sub: null, summary: null, zones: null, history: [], artifacts: new Map(), shownSlices: new Map(), blobUrls: [] });
  }

  function fact(label, value, id) {
    return el('div', {}, el('dt', { text: label }), el('dd', { id: id || null, text: value }));
  }

  function renderJobFacts() {
    const j = page.job, p = j.progress || {}, s = j.scenario || {};
    const wind = s.wind || {};
    const res = s.resolution || {};
    const facts = [
      ['Job id', j.id],
      ['Model', modelName(j.model_id)],
      ['Wind', fmtNumber(wind.speed_m_s, 2) + ' m/s from ' + fmtNumber(wind.direction_deg, 1) + '°'],
      ['Resolution', res.particle_spacing_m ? res.particle_spacing_m + ' m spacing' : fmtNumber(res.target_particles, 0) + ' particles (target)'],
      ['Step', fmtNumber(p.step, 0)],
      ['Simulated time', fmtNumber(p.sim_time_s, 2) + ' / ' + fmtNumber(p.duration_s || s.duration_s, 2) + ' s'],
      ['Particles', fmtNumber(p.particles, 0)],
      ['Steps per second', fmtNumber(p.steps_per_s, 1)],
      ['ETA', etaText(j)],
      ['Worker', j.worker_id || '—'],
      ['Attempts', String(j.attempts) + (j.max_attempts ? ' of ' + j.max_attempts : '')],
      ['Created', fmtTime(j.created_at)],
      ['Started', fmtTime(j.started_at)],
      ['Finished', fmtTime(j.finished_at)],
      ['Status', statusText(j)],
    ];
    $('job-facts').replaceChildren(...facts.map(([k, v]) => fact(k, v, 'fact-' + k.toLowerCase().replace(/[^a-z]+/g, '-'))));
    $('job-title').textContent = jobLabel(j);
    $('job-state').replaceChildren(stateBadge(j.state));
    setProgress($('job-progress'), j, p);
    $('job-cancel').disabled = TERMINAL.has(j.state) || j.cancel_requested;
    $('job-cancel').textContent = j.cancel_requested && !TERMINAL.has(j.state) ? 'Cancel requested' : 'Cancel job';
    const err = $('job-error');
    err.hidden = !j.error;
    err.textContent = j.error ? 'Error: ' + j.error : '';
  }

  // What the job is doing: the worker's note while it runs, the state once
  // it is over (the last heartbeat's note, "time stepping", is stale then).
  function statusText(j) {
    if (TERMINAL.has(j.state)) return j.state + (j.error ? ': ' + j.error : '');
    if (j.state === 'queued') return 'waiting for a worker';
    return (j.progress && j.progress.message) || j.state;
  }

  // ---------- the run's summary (summary.json) ----------
  function have(v) { return typeof v === 'number' && isFinite(v); }

  function pedestrianSlice(sum) {
    const slices = ((sum.fields || {}).slices) || [];
    return slices.find((x) => /pedestrian/.test(x.name || '') && x.speed_ratio) || slices.find((x) => x.speed_ratio) || null;
  }

  function summaryFacts(sum) {
    const rows = [];
    const add = (k, v, ok) => { if (ok) rows.push([k, v]); };
    add('Backend', [sum.backend, sum.device].filter(Boolean).join(' · '), !!sum.backend);
    const other = sum.particles - sum.gas_particles - sum.fixed_particles;
    add('Particles', fmtNumber(sum.particles, 0) + (have(other) && other >= 0
      ? ' (' + fmtNumber(sum.gas_particles, 0) + ' gas, ' + fmtNumber(sum.fixed_particles, 0) + ' fixed, ' + fmtNumber(other, 0) + ' other)' : ''), have(sum.particles));
    add('Particle spacing', fmtNumber(sum.particle_spacing_m, 3) + ' m', have(sum.particle_spacing_m));
    add('Steps', fmtNumber(sum.steps, 0), have(sum.steps));
    add('Simulated time', fmtNumber(sum.sim_time_s, 2) + ' s' + (have(sum.duration_s) ? ' of ' + fmtNumber(sum.duration_s, 2) + ' s' : ''), have(sum.sim_time_s));
    const est = sum.estimate || {};
    add('Flow-throughs', fmtNumber(est.flow_throughs, 2), have(est.flow_throughs));
    add('Wall time', fmtDuration(sum.wall_s), have(sum.wall_s));
    add('Simulated s per wall s', fmtNumber(sum.sim_s_per_wall_s, 4), have(sum.sim_s_per_wall_s));
    add('Particle-steps per second', fmtNumber(sum.particle_steps_per_s, 0), have(sum.particle_steps_per_s));
    add('Time step', fmtNumber(sum.min_dt_s * 1e3, 3) + ' … ' + fmtNumber(sum.max_dt_s * 1e3, 3) + ' ms', have(sum.min_dt_s) && have(sum.max_dt_s));
    add('Snapshots', fmtNumber(sum.snapshots, 0), have(sum.snapshots));
    const f = sum.fields || {};
    const win = f.averaging_window_s;
    add('Averaging window', Array.isArray(win) ? fmtNumber(win[0], 2) + ' … ' + fmtNumber(win[1], 2) + ' s' : '', Array.isArray(win) && win.length === 2);
    const ped = pedestrianSlice(sum);
    if (ped) {
      const r = ped.speed_ratio, u = ped.mean_speed_m_s || {};
      const where = ped.plane || ped.name;
      add('Speed ratio, ' + where, 'mean ' + fmtNumber(r.mean, 2) + ', p95 ' + fmtNumber(r.p95, 2) + ', max ' + fmtNumber(r.max, 2), have(r.mean));
      add('Mean speed, ' + where, 'mean ' + fmtNumber(u.mean, 2) + ', max ' + fmtNumber(u.max, 2) + ' m/s', have(u.mean));
    }
    add('Stopped early', String(sum.stopped), !!sum.stopped);
    return rows;
  }

  function renderSummary() {
    const sum = page.summary;
    const rows = sum ? summaryFacts(sum) : [];
    $('job-summary-section').hidden = !rows.length;
    $('job-summary').replaceChildren(...rows.map(([k, v]) => fact(k, v)));
  }

  // ---------- tracers in zones (tracers/zones.json, summary tracers[]) ----------
  const ZONE_COLOURS = ['#21918c', '#440154', '#e16462', '#3b528b', '#5ec962', '#fca636', '#31688e', '#b5de2b'];
  const ZONES_ARTIFACT = 'tracers/zones.json';

  async function loadZones(id) {
    if (!page.artifacts.has(ZONES_ARTIFACT)) return;
    try {
      const res = await fetch(artifactUrl(id, ZONES_ARTIFACT), { headers: headers() });
      if (!res.ok) return;
      const series = await res.json();
      if (page.id !== id) return;
      page.zones = series;
      renderZones();
    } catch (_) { /* no zone series to show */ }
  }

  // One line per zone: its tracer count against simulated time.
  function renderZones() {
    const z = page.zones;
    const records = (z && Array.isArray(z.records)) ? z.records : [];
    const names = (z && Array.isArray(z.zones)) ? z.zones : [];
    renderTracerRows();
    if (!records.length || !names.length) return;
    $('job-tracers-section').hidden = false;
    const W = 640, H = 240, L = 56, R = 120, T = 12, B = 36;
    const svg = svgEl('svg', { viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-label': 'Tracers inside each zone against simulated time' });
    const tMax = Math.max(...records.map((r) => r.sim_time_s), 1e-9);
    const counts = (name) => records.map((r) => {
      const c = (r.zones || []).find((x) => x.zone === name);
      return c ? c.count : 0;
    });
    const cMax = Math.max(1, ...names.flatMap(counts));
    const x = (t) => L + t / tMax * (W - L - R);
    const y = (c) => T + (1 - c / cMax) * (H - T - B);
    const ticks = [0, 0.25, 0.5, 0.75, 1].map((f) => Math.round(f * cMax));
    for (const c of new Set(ticks)) {
      svg.append(svgEl('line', { class: 'gridline', x1: L, x2: W - R, y1: y(c), y2: y(c) }));
      svg.append(svgEl('text', { x: L - 6, y: y(c) + 4, 'text-anchor': 'end', text: fmtNumber(c, 0) }));
    }
    for (const f of [0, 0.5, 1]) {
      svg.append(svgEl('text', { x: x(f * tMax), y: H - B + 16, 'text-anchor': 'middle', text: fmtNumber(f * tMax, 2) + ' s' }));
    }
    svg.append(svgEl('line', { class: 'axis', x1: L, x2: L, y1: T, y2: H - B }));
    svg.append(svgEl('line', { class: 'axis', x1: L, x2: W - R, y1: H - B, y2: H - B }));
    svg.append(svgEl('text', { x: (L + W - R) / 2, y: H - 4, 'text-anchor': 'middle', text: 'simulated time' }));
    names.forEach((name, k) => {
      const colour = ZONE_COLOURS[k % ZONE_COLOURS.length];
      const cs = counts(name);
      const pts = records.map((r, i) => x(r.sim_time_s).toFixed(1) + ',' + y(cs[i]).toFixed(1)).join(' ');
      svg.append(svgEl('polyline', { class: 'zone-series', points: pts, fill: 'none', stroke: colour, 'stroke-width': 2, 'data-zone': name, 'data-last': cs[cs.length - 1] }));
      const ly = T + 14 + 16 * k;
      svg.append(svgEl('line', { x1: W - R + 8, x2: W - R + 24, y1: ly - 4, y2: ly - 4, stroke: colour, 'stroke-width': 3 }));
      svg.append(svgEl('text', { x: W - R + 28, y: ly, text: name + ' (' + fmtNumber(cs[cs.length - 1], 0) + ')' }));
    });
    $('job-tracers').replaceChildren(svg);
  }

  function renderTracerRows() {
    const rows = (page.summary && Array.isArray(page.summary.tracers)) ? page.summary.tracers.filter((r) => r.zone) : [];
    $('job-tracers-table').hidden = !rows.length;
    if (rows.length) $('job-tracers-section').hidden = false;
    const secs = (v) => (have(v) ? fmtNumber(v, 2) + ' s' : '—');
    $('job-tracers-rows').replaceChildren(...rows.map((r) => el('tr', {},
      el('td', { text: r.release }), el('td', { text: r.zone }),
      el('td', { class: 'num', text: fmtNumber(r.entered, 0) }),
      el('td', { class: 'num', text: fmtNumber(r.fraction_entered, 3) }),
      el('td', { class: 'num', text: secs(r.first_arrival_s) }),
      el('td', { class: 'num', text: secs(r.mean_residence_s) }))));
  }

  // job.summary, else the summary.json artifact (a job from an older server).
  async function loadSummary(id) {
    if (page.job && page.job.summary && typeof page.job.summary === 'object') {
      page.summary = page.job.summary;
    } else if (page.artifacts.has('summary.json')) {
      try {
        const res = await fetch(artifactUrl(id, 'summary.json'), { headers: headers() });
        if (res.ok) page.summary = await res.json();
      } catch (_) { /* no summary to show */ }
    }
    if (page.id === id) { renderSummary(); renderTracerRows(); }
  }

  function pushHistory(t, fraction) {
    if (!isFinite(t) || !isFinite(fraction)) return;
    const last = page.history[page.history.length - 1];
    // Replayed events arrive all at once on (re)connect; only forward progress is charted.
    if (last && (fraction < last.f || t < last.t)) return;
    if (last && fraction === last.f && t - last.t < 1) return;
    page.history.push({ t, f: fraction });
  }

  function renderChart() {
    const W = 640, H = 240, L = 48, R = 14, T = 12, B = 36;
    const svg = svgEl('svg', { viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-label': 'Progress (percent) against wall-clock time' });
    const hist = page.history;
    const t0 = hist.length ? hist[0].t : Date.now() / 1000;
    let t1 = hist.length ? hist[hist.length - 1].t : t0 + 1;
    if (t1 - t0 < 10) t1 = t0 + 10;
    const x = (t) => L + (t - t0) / (t1 - t0) * (W - L - R);
    const y = (f) => T + (1 - f) * (H - T - B);
    for (let k = 0; k <= 4; k++) {
      const f = k / 4;
      svg.append(svgEl('line', { class: 'gridline', x1: L, x2: W - R, y1: y(f), y2: y(f) }));
      svg.append(svgEl('text', { x: L - 6, y: y(f) + 4, 'text-anchor': 'end', text: (f * 100) + ' %' }));
    }
    const span = t1 - t0;
    const step = [1, 2, 5, 10, 15, 30, 60, 120, 300, 600, 900, 1800, 3600, 7200, 14400].find((s) => span / s <= 6) || 28800;
    for (let s = 0; s <= span + 1e-9; s += step) {
      svg.append(svgEl('line', { class: 'gridline', x1: x(t0 + s), x2: x(t0 + s), y1: T, y2: H - B }));
      svg.append(svgEl('text', { x: x(t0 + s), y: H - B + 16, 'text-anchor': 'middle', text: fmtDuration(s) }));
    }
    svg.append(svgEl('line', { class: 'axis', x1: L, x2: L, y1: T, y2: H - B }));
    svg.append(svgEl('line', { class: 'axis', x1: L, x2: W - R, y1: H - B, y2: H - B }));
    svg.append(svgEl('text', { x: (L + W - R) / 2, y: H - 4, 'text-anchor': 'middle', text: 'wall-clock time since start' }));
    if (hist.length) {
      const pts = hist.map((h) => x(h.t).toFixed(1) + ',' + y(h.f).toFixed(1)).join(' ');
      svg.append(svgEl('polyline', { class: 'series', points: pts }));
      for (const h of hist.slice(-1)) svg.append(svgEl('circle', { cx: x(h.t), cy: y(h.f), r: 3.5, fill: '#21918c' }));
    }
    $('job-chart').replaceChildren(svg);
  }

  function addLog(message, at) {
    const li = el('li', {}, el('time', { text: at ? new Date(at).toLocaleTimeString() : new Date().toLocaleTimeString() }), message);
    $('job-log').append(li);
    li.scrollIntoView({ block: 'nearest' });
  }

  async function downloadWithToken(ev) {
    if (!token()) return; // plain link works without auth
    ev.preventDefault();
    const a = ev.currentTarget;
    try {
      const res = await fetch(a.href, { headers: headers() });
      if (!res.ok) throw new ApiError(res.status, await res.json().catch(() => null));
      const url = URL.createObjectURL(await res.blob());
      const tmp = el('a', { href: url, download: a.getAttribute('download') || '' });
      document.body.append(tmp);
      tmp.click();
      tmp.remove();
      setTimeout(() => URL.revokeObjectURL(url), 60000);
    } catch (e) {
      if (!authHint(e)) showBanner('Download failed: ' + e.message);
    }
  }

  function renderArtifacts() {
    const rows = [...page.artifacts.values()].sort((a, b) => a.name.localeCompare(b.name));
    $('job-artifacts').replaceChildren(...rows.map((a) => el('tr', {},
      el('td', {}, el('a', { href: artifactUrl(page.id, a.name), download: a.name.split('/').pop(), onclick: downloadWithToken, text: a.name })),
      el('td', { class: 'num', text: fmtBytes(a.bytes) }),
      el('td', { text: a.content_type || '' }),
      el('td', { text: fmtTime(a.created_at) }))));
    if (!rows.length) {
      $('job-artifacts').replaceChildren(el('tr', {}, el('td', { colspan: 4, class: 'muted', text: 'No artifacts yet.' })));
    }
    renderSlices();
  }

  // slices/<name>_t<seconds>.png while running, slices/mean_<name>.png at the end.
  function latestSlices() {
    const latest = new Map();
    const means = [];
    for (const a of page.artifacts.values()) {
      let m = a.name.match(/^slices\/mean_(.+)\.png$/);
      if (m) { means.push({ key: 'mean_' + m[1], name: a.name, caption: m[1] + ' — time average' }); continue; }
      m = a.name.match(/^slices\/tracers_(.+)\.png$/);
      if (m) { means.push({ key: 'tracers_' + m[1], name: a.name, caption: m[1] + ' — airborne tracers per cell, end of run' }); continue; }
      m = a.name.match(/^slices\/(.+)_t(\d+(?:\.\d+)?)\.png$/);
      if (m) {
        const t = parseFloat(m[2]);
        const cur = latest.get(m[1]);
        if (!cur || t > cur.t) latest.set(m[1], { key: m[1], name: a.name, t, caption: m[1] + ' — t = ' + t + ' s' });
        continue;
      }
      m = a.name.match(/^slices\/(.+)\.png$/);
      if (m && !latest.has(m[1])) latest.set(m[1], { key: m[1], name: a.name, t: -1, caption: m[1] });
    }
    const byKey = (a, b) => a.key.localeCompare(b.key);
    return means.sort(byKey).concat([...latest.values()].sort(byKey));
  }

  async function imageSrc(name) {
    const url = artifactUrl(page.id, name);
    if (!token()) return url;
    const res = await fetch(url, { headers: headers() });
    if (!res.ok) throw new ApiError(res.status, null);
    const blobUrl = URL.createObjectURL(await res.blob());
    page.blobUrls.push(blobUrl);
    return blobUrl;
  }

  function renderSlices() {
    const box = $('job-slices');
    const items = latestSlices();
    $('slices-empty').hidden = items.length > 0;
    for (const it of items) {
      let fig = box.querySelector(`figure[data-key="${CSS.escape(it.key)}"]`);
      if (!fig) {
        fig = el('figure', { 'data-key': it.key },
          el('img', { alt: 'Slice ' + it.caption, loading: 'eager' }),
          el('figcaption'));
        box.append(fig);
      }
      if (page.shownSlices.get(it.key) === it.name) continue;
      page.shownSlices.set(it.key, it.name);
      const img = fig.querySelector('img');
      const jobId = page.id;
      imageSrc(it.name).then((src) => {
        if (page.id !== jobId) return;
        img.src = src;
        img.alt = 'Slice ' + it.caption;
        img.dataset.artifact = it.name;
        fig.querySelector('figcaption').textContent = it.caption;
      }).catch((e) => { authHint(e); });
    }
  }

  async function loadJobPage(id) {
    closeJobPage();
    page.id = id;
    $('job-log').replaceChildren();
    $('job-slices').replaceChildren();
    $('job-facts').replaceChildren();
    $('job-summary').replaceChildren();
    $('job-summary-section').hidden = true;
    $('job-scenario').textContent = '';
    $('job-title').textContent = 'Job ' + id;
    let job, arts;
    try {
      [job, arts] = await Promise.all([
        api('GET', '/v1/jobs/' + encodeURIComponent(id)),
        api('GET', '/v1/jobs/' + encodeURIComponent(id) + '/artifacts').catch(() => []),
        loadModelNames(),
      ]);
    } catch (e) {
      if (!authHint(e)) showBanner('Could not load job ' + id + ': ' + e.message);
      return;
    }
    if (page.id !== id) return;
    showBanner('');
    page.job = job;
    const list = Array.isArray(arts) ? arts : (arts && arts.artifacts) || [];
    for (const a of list) page.artifacts.set(a.name, a);
    $('job-scenario').textContent = JSON.stringify(job.scenario, null, 2);
    document.title = jobLabel(job) + ' — aerosph';
    if (job.started_at) pushHistory(new Date(job.started_at).getTime() / 1000, 0);
    const p = job.progress || {};
    const now = job.finished_at ? new Date(job.finished_at).getTime() / 1000 : Date.now() / 1000;
    if (job.started_at && isFinite(p.fraction)) pushHistory(now, job.state === 'succeeded' ? 1 : p.fraction);
    renderJobFacts();
    renderChart();
    renderArtifacts();
    loadSummary(id);
    $('job-tracers-section').hidden = true;
    $('job-tracers').replaceChildren();
    loadZones(id);
    // A finished job's stream is its history: the server replays its states
    // and last log lines (and says when older ones were cut), then ends.
    page.sub = subscribe(id, TERMINAL.has(job.state) ? historyHandlers(id) : liveHandlers(id));
  }

  function logLine(l) {
    addLog((l.source ? '[' + l.source + '] ' : '') + l.message, l.at);
  }

  function stateLine(s) {
    addLog('state: ' + s.state + (s.error ? ' — ' + s.error : ''), s.at);
  }

  // For a job that was over when the page opened: only the log is filled.
  function historyHandlers(id) {
    return {
      state(s) { if (page.id === id) stateLine(s); },
      log(l) { if (page.id === id) logLine(l); },
    };
  }

  function liveHandlers(id) {
    return {
      progress(pr) {
        if (page.id !== id) return;
        page.job.progress = pr;
        if (page.job.state === 'queued') page.job.state = 'running';
        if (!page.history.length) pushHistory(Date.now() / 1000, 0);
        pushHistory(Date.now() / 1000, pr.fraction);
        renderJobFacts();
        renderChart();
      },
      state(s) {
        if (page.id !== id) return;
        page.job.state = s.state;
        if (s.state === 'running' && !page.job.started_at) page.job.started_at = s.at;
        if (s.error) page.job.error = s.error;
        if (s.worker_id) page.job.worker_id = s.worker_id;
        stateLine(s);
        if (s.state === 'running' && !page.history.length) pushHistory(new Date(s.at || Date.now()).getTime() / 1000, 0);
        renderJobFacts();
        if (TERMINAL.has(s.state)) {
          if (s.state === 'succeeded') { pushHistory(Date.now() / 1000, 1); renderChart(); }
          // Final numbers, summary and the artifacts list as stored.
          Promise.all([
            api('GET', '/v1/jobs/' + encodeURIComponent(id)),
            api('GET', '/v1/jobs/' + encodeURIComponent(id) + '/artifacts'),
          ]).then(([j, a]) => {
            if (page.id !== id) return;
            page.job = j;
            for (const x of (Array.isArray(a) ? a : [])) page.artifacts.set(x.name, x);
            renderJobFacts();
            renderArtifacts();
            loadSummary(id);
            loadZones(id);
          }).catch(() => {});
        }
      },
      artifact(a) {
        if (page.id !== id) return;
        page.artifacts.set(a.name, a);
        renderArtifacts();
      },
      log(l) { if (page.id === id) logLine(l); },
    };
  }

  async function cancelJob() {
    if (!page.id) return;
    const btn = $('job-cancel');
    btn.disabled = true;
    try {
      await api('POST', '/v1/jobs/' + encodeURIComponent(page.id) + '/cancel');
      addLog('cancel requested');
      const j = await api('GET', '/v1/jobs/' + encodeURIComponent(page.id));
      page.job = j;
      renderJobFacts();
    } catch (e) {
      btn.disabled = false;
      if (!authHint(e)) showBanner('Cancel failed: ' + e.message);
    }
  }

  // ---------- new job form ----------
  const FIELD_INPUTS = {
    'model_id': 'model-id', 'name': 'f-name', 'wind.speed_m_s': 'f-speed', 'wind.direction_deg': 'f-direction',
    'wind.reference_height_m': 'f-refheight', 'wind.profile.roughness_length_m': 'f-z0', 'wind.profile.exponent': 'f-alpha',
    'air.temperature_c': 'f-temp', 'air.pressure_pa': 'f-pressure', 'air.lapse_rate_k_per_km': 'f-lapse',
    'resolution.target_particles': 'f-target', 'resolution.particle_spacing_m': 'f-spacing', 'duration_s': 'f-duration',
    'domain.upstream_m': 'f-upstream', 'domain.downstream_m': 'f-downstream', 'domain.lateral_m': 'f-lateral',
    'domain.height_m': 'f-height', 'domain.ground_z_m': 'f-groundz', 'outputs.snapshot_interval_s': 'f-interval',
    'outputs.slice_heights_m': 'f-heights', 'outputs.vertical_slices': 'f-vslices', 'outputs.point_cloud_stride': 'f-stride',
    'outputs.probes': 'f-probes', 'backend': 'f-backend', 'model_bbox_m': 'stl-file',
  };

  function inputFor(field) {
    let f = field;
    while (f) {
      if (FIELD_INPUTS[f]) return $(FIELD_INPUTS[f]);
      const next = f.replace(/(\[\d+\]|\.[^.[\]]+)$/, '');
      if (next === f) break;
      f = next;
    }
    return null;
  }

  class FormError extends Error {
    constructor(field, message) { super(message); this.field = field; }
  }

  function num(id, field, required) {
    const raw = $(id).value.trim();
    if (raw === '') {
      if (required) throw new FormError(field, 'is required');
      return null;
    }
    const v = Number(raw);
    if (!isFinite(v)) throw new FormError(field, 'must be a number, got "' + raw + '"');
    return v;
  }

  function listOfNumbers(id, field) {
    const raw = $(id).value.trim();
    if (!raw) return [];
    return raw.split(/[\s,;]+/).filter(Boolean).map((s) => {
      const v = Number(s);
      if (!isFinite(v)) throw new FormError(field, 'must be numbers separated by commas, got "' + s + '"');
      return v;
    });
  }

  function buildScenario(modelId) {
    const profileKind = $('f-profile').value;
    const profile = profileKind === 'log' ? { kind: 'log', roughness_length_m: num('f-z0', 'wind.profile.roughness_length_m', true) }
      : profileKind === 'power' ? { kind: 'power', exponent: num('f-alpha', 'wind.profile.exponent', true) }
        : { kind: 'uniform' };
    const resolution = $('f-resmode').value === 'spacing'
      ? { particle_spacing_m: num('f-spacing', 'resolution.particle_spacing_m', true) }
      : { target_particles: num('f-target', 'resolution.target_particles', true) };
    const vslices = $('f-vslices').value.trim() ? $('f-vslices').value.trim().split(/[\s,;]+/).filter(Boolean).map((s) => {
      const m = s.match(/^([xyXY])\s*[:=]\s*(-?[\d.eE+-]+)$/);
      if (!m || !isFinite(Number(m[2]))) throw new FormError('outputs.vertical_slices', 'write each as axis:offset, e.g. y:0 or x:-20; got "' + s + '"');
      return { axis: m[1].toLowerCase(), offset_m: Number(m[2]) };
    }) : [];
    const probes = $('f-probes').value.split('\n').map((l) => l.trim()).filter(Boolean).map((line) => {
      const parts = line.split(/[\s,;]+/);
      const xyz = parts.slice(1).map(Number);
      if (parts.length !== 4 || !xyz.every(isFinite)) throw new FormError('outputs.probes', 'write each probe as "name x y z", got "' + line + '"');
      return { name: parts[0], position_m: xyz };
    });
    const scenario = {
      model_id: modelId,
      wind: {
        speed_m_s: num('f-speed', 'wind.speed_m_s', true),
        direction_deg: num('f-direction', 'wind.direction_deg', true),
        reference_height_m: num('f-refheight', 'wind.reference_height_m', true),
        profile,
      },
      air: {
        temperature_c: num('f-temp', 'air.temperature_c', true),
        pressure_pa: num('f-pressure', 'air.pressure_pa', true),
        lapse_rate_k_per_km: num('f-lapse', 'air.lapse_rate_k_per_km', true),
      },
      resolution,
      domain: {
        upstream_m: num('f-upstream', 'domain.upstream_m', false),
        downstream_m: num('f-downstream', 'domain.downstream_m', false),
        lateral_m: num('f-lateral', 'domain.lateral_m', false),
        height_m: num('f-height', 'domain.height_m', false),
        ground_z_m: num('f-groundz', 'domain.ground_z_m', false),
      },
      duration_s: num('f-duration', 'duration_s', true),
      outputs: {
        snapshot_interval_s: num('f-interval', 'outputs.snapshot_interval_s', true),
        slice_heights_m: listOfNumbers('f-heights', 'outputs.slice_heights_m'),
        vertical_slices: vslices,
        point_cloud_stride: num('f-stride', 'outputs.point_cloud_stride', true),
        probes,
      },
      backend: $('f-backend').value,
    };
    scenario.name = $('f-name').value.trim() || defaultJobName();
    return scenario;
  }

  // An unnamed job is named by its model and wind, so the list never shows ids.
  function defaultJobName() {
    let model;
    if ($('model-source').value === 'upload') {
      const file = $('stl-file').files[0];
      model = $('model-name').value.trim() || (file ? file.name.replace(/\.stl$/i, '') : 'model');
    } else {
      model = modelName($('model-id').value);
    }
    return model + ', ' + ($('f-speed').value.trim() || '?') + ' m/s from ' + ($('f-direction').value.trim() || '?') + '°';
  }

  function clearFieldErrors() {
    for (const e of document.querySelectorAll('#new-form [aria-invalid]')) e.removeAttribute('aria-invalid');
    for (const e of document.querySelectorAll('#new-form .field-error')) e.remove();
  }

  function clearFormErrors() {
    $('form-errors').replaceChildren();
    clearFieldErrors();
  }

  // Marks each named field and writes its message right below it; returns
  // the first marked input.
  function markFields(items) {
    let first = null;
    for (const { field, message } of items) {
      const input = field ? inputFor(field) : null;
      if (!input) continue;
      input.setAttribute('aria-invalid', 'true');
      input.after(el('span', { class: 'field-error', role: 'alert', 'data-field': field, text: message }));
      first = first || input;
    }
    return first;
  }

  function showFormErrors(items) {
    const ul = $('form-errors');
    ul.replaceChildren(...items.map(({ field, message }) => el('li', {}, field ? el('code', { text: field }) : null, field ? ' ' : null, message)));
    clearFieldErrors();
    const first = markFields(items);
    if (first) first.focus();
  }

  // ---------- the STL's bounding box, read here before any upload ----------
  const UNIT_M = { m: 1, cm: 0.01, mm: 0.001, ft: 0.3048 };
  const stlBox = { file: null, box: null };

  function growBox(box, x, k) {
    if (x < box.min[k]) box.min[k] = x;
    if (x > box.max[k]) box.max[k] = x;
  }

  function emptyBox() { return { min: [Infinity, Infinity, Infinity], max: [-Infinity, -Infinity, -Infinity] }; }

  function finiteBox(box) { return box.min.concat(box.max).every(isFinite) ? box : null; }

  // Binary STL: 80-byte header, u32 count, 50 bytes a triangle.
  function binaryStlBox(buf) {
    if (buf.byteLength < 84) return null;
    const dv = new DataView(buf);
    const n = dv.getUint32(80, true);
    if (n === 0 || 84 + 50 * n !== buf.byteLength) return null;
    const box = emptyBox();
    for (let t = 0; t < n; t++) {
      const o = 84 + 50 * t + 12;
      for (let v = 0; v < 9; v++) growBox(box, dv.getFloat32(o + 4 * v, true), v % 3);
    }
    return finiteBox(box);
  }

  function asciiStlBox(text) {
    const box = emptyBox();
    const re = /vertex\s+(\S+)\s+(\S+)\s+(\S+)/gi;
    let m, any = false;
    while ((m = re.exec(text))) {
      any = true;
      for (let k = 0; k < 3; k++) growBox(box, Number(m[k + 1]), k);
    }
    return any ? finiteBox(box) : null;
  }

  // The file's bounding box in metres (its coordinates in the form's units).
  async function stlBoxMetres(file) {
    if (stlBox.file !== file) {
      const buf = await file.arrayBuffer();
      stlBox.box = binaryStlBox(buf) || asciiStlBox(new TextDecoder().decode(buf));
      stlBox.file = file;
    }
    if (!stlBox.box) throw new FormError('model_bbox_m', 'cannot read ' + file.name + ' as a binary or ASCII STL');
    const k = UNIT_M[$('model-units').value] || 1;
    return { min: stlBox.box.min.map((v) => v * k), max: stlBox.box.max.map((v) => v * k) };
  }

  // ---------- the estimate (POST /v1/jobs/estimate) ----------
  // available: false once the server answered that it has no estimate endpoint.
  const est = { timer: null, seq: 0, available: null };

  // The estimate's body: the scenario with the chosen model's id, or the
  // bounding box of the file still to upload; null when no model is chosen.
  async function estimateScenario() {
    if ($('model-source').value === 'upload') {
      const file = $('stl-file').files[0];
      if (!file) return null;
      const bbox = await stlBoxMetres(file);
      const scenario = buildScenario(null);
      delete scenario.model_id;
      scenario.model_bbox_m = bbox;
      return scenario;
    }
    const id = $('model-id').value;
    return id ? buildScenario(id) : null;
  }

  // → the estimate, or null when this server has no estimate endpoint.
  async function requestEstimate(scenario) {
    try {
      return await api('POST', '/v1/jobs/estimate', scenario);
    } catch (e) {
      if (e instanceof ApiError && (e.status === 404 || e.status === 405) && !(e.details && e.details.field)) return null;
      throw e;
    }
  }

  // Without an estimate endpoint the submit route itself checks the
  // scenario: with a model id that never exists, a valid scenario fails on
  // model_id alone (validation comes first), so nothing is uploaded for an
  // invalid one.
  async function checkWithoutEstimate(scenario) {
    try {
      await api('POST', '/v1/jobs', Object.assign({}, scenario, { model_bbox_m: undefined, model_id: '00000000-0000-0000-0000-000000000000' }));
    } catch (e) {
      if (e instanceof ApiError && e.status === 422 && e.details && e.details.field === 'model_id') return;
      throw e;
    }
  }

  function scheduleEstimate() {
    if (est.timer) clearTimeout(est.timer);
    est.timer = setTimeout(() => { est.timer = null; runEstimate(); }, 400);
  }

  async function runEstimate() {
    const seq = ++est.seq;
    let result = null, items = null;
    try {
      const scenario = await estimateScenario();
      if (!scenario) {
        if (seq === est.seq && est.available !== false) renderEstimateNote('Choose a model to see what the job would cost.');
        return;
      }
      result = await requestEstimate(scenario);
    } catch (e) {
      items = e instanceof FormError ? [{ field: e.field, message: e.message }] : apiErrorItems(e);
    }
    if (seq !== est.seq) return;
    clearFieldErrors();
    if (items) { renderEstimateErrors(items); return; }
    est.available = result !== null;
    if (result === null) { $('estimate').hidden = true; return; }
    renderEstimate(result);
  }

  function renderEstimateNote(text) {
    $('estimate').hidden = false;
    $('estimate-facts').replaceChildren();
    $('estimate-warnings').replaceChildren();
    $('estimate-note').textContent = text;
    $('estimate').classList.remove('invalid');
  }

  function renderEstimateErrors(items) {
    if (est.available === false) { markFields(items); return; }
    renderEstimateNote('Not a job the server would run: ' + items.map((x) => (x.field ? x.field + ' ' : '') + x.message).join('; '));
    $('estimate').classList.add('invalid');
    markFields(items);
  }

  function estimateFacts(e) {
    const p = e.particles || {};
    const byType = Object.entries(p.by_type || {}).filter(([, v]) => v > 0).map(([k, v]) => fmtNumber(v, 0) + ' ' + k).join(', ');
    const rows = [
      ['Particles', fmtNumber(p.total, 0) + (byType ? ' (' + byType + ')' : '')],
      ['Particle spacing', have(e.particle_spacing_m) ? fmtNumber(e.particle_spacing_m, 3) + ' m' : '—'],
      ['Memory', have(e.memory_bytes) ? fmtBytes(e.memory_bytes) : '—'],
      ['Steps', fmtNumber(e.steps, 0)],
      ['Flow-throughs', fmtNumber(e.flow_throughs, 2)],
    ];
    if (Array.isArray(p.by_level) && p.by_level.length > 1) {
      rows.push(['Particles by level', p.by_level.map((l) => fmtNumber(typeof l === 'number' ? l : l.particles, 0)).join(' / ')]);
    }
    for (const [backend, s] of Object.entries(e.wall_s || {})) {
      rows.push(['Wall time, ' + backend.toUpperCase(), have(s) ? fmtDuration(s) : 'no worker offers it']);
    }
    return rows;
  }

  function renderEstimate(e) {
    renderEstimateNote('');
    $('estimate-facts').replaceChildren(...estimateFacts(e).map(([k, v]) => fact(k, v, 'est-' + k.toLowerCase().replace(/[^a-z]+/g, '-'))));
    $('estimate-warnings').replaceChildren(...(e.warnings || []).map((w) =>
      el('li', { 'data-code': w.code || '' }, w.message || w.code)));
  }

  function apiErrorItems(e) {
    if (e instanceof ApiError && e.details && Array.isArray(e.details.errors) && e.details.errors.length) {
      return e.details.errors.map((x) => ({ field: x.field, message: x.message }));
    }
    const field = e instanceof ApiError && e.details && typeof e.details.field === 'string' ? e.details.field : null;
    return [{ field, message: e.message }];
  }

  async function loadModels() {
    const sel = $('model-id');
    const byId = await loadModelNames(true);
    if (models.error) {
      sel.replaceChildren(el('option', { value: '', text: 'could not list models: ' + models.error.message }));
      return;
    }
    const items = [...byId.values()];
    sel.replaceChildren(...items.map((m) => el('option', { value: m.id,
      text: m.name + ' — ' + fmtNumber(m.triangles, 0) + ' triangles, ' + fmtTime(m.created_at) })));
    if (!items.length) sel.replaceChildren(el('option', { value: '', text: 'no models uploaded yet' }));
  }

  function syncFormVisibility() {
    const upload = $('model-source').value === 'upload';
    for (const e of document.querySelectorAll('#new-form .upload')) e.hidden = !upload;
    for (const e of document.querySelectorAll('#new-form .existing')) e.hidden = upload;
    $('submit-job').textContent = upload ? 'Upload and submit' : 'Submit job';
    const prof = $('f-profile').value;
    for (const e of document.querySelectorAll('#new-form .p-log')) e.hidden = prof !== 'log';
    for (const e of document.querySelectorAll('#new-form .p-power')) e.hidden = prof !== 'power';
    const spacing = $('f-resmode').value === 'spacing';
    for (const e of document.querySelectorAll('#new-form .r-spacing')) e.hidden = !spacing;
    for (const e of document.querySelectorAll('#new-form .r-target')) e.hidden = spacing;
  }

  // Checks the job (the estimate, or the submit route itself) before the
  // model is uploaded, so a rejected submit leaves no model behind.
  async function submitForm(ev) {
    ev.preventDefault();
    clearFormErrors();
    const status = $('submit-status');
    const btn = $('submit-job');
    btn.disabled = true;
    try {
      const upload = $('model-source').value === 'upload';
      const file = upload ? $('stl-file').files[0] : null;
      if (upload && !file) throw new FormError('model_bbox_m', 'Choose an STL file to upload.');
      if (!upload && !$('model-id').value) throw new FormError('model_id', 'Choose a model.');
      status.textContent = 'Checking the job…';
      const scenario = await estimateScenario();
      const estimate = await requestEstimate(scenario);
      if (estimate) renderEstimate(estimate); else await checkWithoutEstimate(scenario);
      let modelId = $('model-id').value;
      if (upload) {
        const name = $('model-name').value.trim() || file.name.replace(/\.stl$/i, '');
        const q = new URLSearchParams({ name, units: $('model-units').value });
        status.textContent = 'Uploading ' + file.name + ' (' + fmtBytes(file.size) + ')…';
        const model = await api('POST', '/v1/models?' + q.toString(), file);
        modelId = model.id;
        models.byId.set(model.id, model);
        status.textContent = 'Uploaded model ' + model.name + ': ' + fmtNumber(model.triangles, 0) + ' triangles. Submitting job…';
      }
      const job = await api('POST', '/v1/jobs', buildScenario(modelId));
      status.textContent = 'Job submitted.';
      location.hash = '#/jobs/' + job.id;
    } catch (e) {
      status.textContent = '';
      if (e instanceof FormError) showFormErrors([{ field: e.field, message: e.message }]);
      else showFormErrors(apiErrorItems(e));
    } finally {
      btn.disabled = false;
    }
  }

  // ---------- comfort studies ----------
  // The studies list and one study's page, refreshed by polling while the
  // study is not finished (its jobs' progress changes every heartbeat).
  const study = { id: null, timer: null, blobUrls: [], shownMaps: new Set() };
  const STUDY_MAPS = ['comfort.png', 'safety.png', 'wind_rose.png'];

  function studyArtifactUrl(id, name) {
    return '/v1/studies/' + encodeURIComponent(id) + '/artifacts/' + name.split('/').map(encodeURIComponent).join('/');
  }

  function closeStudyPage() {
    if (study.timer) clearTimeout(study.timer);
    for (const u of study.blobUrls) URL.revokeObjectURL(u);
    Object.assign(study, { id: null, timer: null, blobUrls: [], shownMaps: new Set() });
  }

  function progressBox(frac, state) {
    const box = el('div', { class: 'progress', role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100 },
      el('div', { class: 'bar' }), el('span', { class: 'label' }));
    setProgress(box, { state }, { fraction: frac });
    return box;
  }

  async function loadStudies() {
    try {
      const res = await api('GET', '/v1/studies?limit=100');
      const body = $('studies-body');
      body.replaceChildren();
      for (const s of res.studies) {
        body.append(el('tr', { 'data-id': s.id },
          el('td', {}, el('a', { href: '#/studies/' + s.id, text: s.name || s.id.slice(0, 8) })),
          el('td', {}, stateBadge(s.state)),
          el('td', { text: String(s.directions_deg.length) }),
          el('td', { text: s.criteria }),
          el('td', {}, progressBox(s.progress.fraction, s.state)),
          el('td', { text: fmtTime(s.created_at) })));
      }
      $('studies-empty').hidden = res.studies.length > 0;
    } catch (e) {
      if (!authHint(e)) showBanner('Could not list the studies: ' + e.message);
    }
  }

  async function loadStudyPage(id) {
    if (study.id !== id) { closeStudyPage(); study.id = id; $('study-maps').replaceChildren(); }
    let s;
    try {
      s = await api('GET', '/v1/studies/' + encodeURIComponent(id));
    } catch (e) {
      if (!authHint(e)) showBanner('Could not load the study: ' + e.message);
      return;
    }
    if (study.id !== id) return;
    renderStudy(s);
    if (s.state === 'succeeded') await renderStudyOutputs(s);
    else if (TERMINAL.has(s.state)) await renderStudyArtifacts(s);
    if (!TERMINAL.has(s.state)) study.timer = setTimeout(() => loadStudyPage(id), 2000);
  }

  function renderStudy(s) {
    $('study-title').textContent = s.name || ('Study ' + s.id.slice(0, 8));
    $('study-state').replaceWith(Object.assign(stateBadge(s.state), { id: 'study-state' }));
    setProgress($('study-progress'), { state: s.state }, s.progress);
    $('study-cancel').hidden = TERMINAL.has(s.state);
    $('study-facts').replaceChildren(
      fact('Model', modelName(s.model_id)),
      fact('Criteria', s.criteria),
      fact('Directions', s.directions_deg.map((d) => fmtNumber(d, 1) + '°').join(', ')),
      fact('Climate', s.climate.sectors.length + ' sectors at ' + fmtNumber(s.climate.reference_height_m, 1) + ' m'),
      fact('Pedestrian height', fmtNumber(s.pedestrian_height_m, 2) + ' m'),
      fact('Jobs', s.progress.jobs_succeeded + ' of ' + s.progress.jobs_total + ' succeeded'),
      fact('Created', fmtTime(s.created_at)),
      fact('Finished', fmtTime(s.finished_at)));
    const err = $('study-error');
    err.hidden = !s.error;
    err.textContent = s.error || '';
    $('study-jobs').replaceChildren(...s.jobs.map((j) => el('tr', { 'data-job': j.job_id },
      el('td', { text: fmtNumber(j.direction_deg, 1) + '°' }),
      el('td', {}, el('a', { href: '#/jobs/' + j.job_id, text: j.job_id.slice(0, 8) })),
      el('td', {}, stateBadge(j.state)),
      el('td', {}, progressBox(j.fraction, j.state)),
      el('td', { text: String(j.attempts) }))));
  }

  async function studyImage(id, name) {
    const url = studyArtifactUrl(id, name);
    if (!token()) return url;
    const res = await fetch(url, { headers: headers() });
    if (!res.ok) throw new ApiError(res.status, null);
    const blobUrl = URL.createObjectURL(await res.blob());
    study.blobUrls.push(blobUrl);
    return blobUrl;
  }

  async function renderStudyArtifacts(s) {
    let arts = [];
    try { arts = await api('GET', '/v1/studies/' + encodeURIComponent(s.id) + '/artifacts'); } catch (_) { return []; }
    $('study-artifacts').replaceChildren(...arts.map((a) => el('tr', {},
      el('td', {}, el('a', { href: studyArtifactUrl(s.id, a.name), download: a.name, onclick: downloadWithToken, text: a.name })),
      el('td', { text: fmtBytes(a.bytes) }))));
    return arts;
  }

  async function renderStudyOutputs(s) {
    const arts = await renderStudyArtifacts(s);
    const names = new Set(arts.map((a) => a.name));
    const box = $('study-maps');
    for (const name of STUDY_MAPS.filter((n) => names.has(n) && !study.shownMaps.has(n))) {
      study.shownMaps.add(name);
      try {
        const src = await studyImage(s.id, name);
        box.append(el('figure', { 'data-name': name }, el('img', { src, alt: name.replace('.png', '').replace('_', ' ') + ' map' }),
          el('figcaption', { text: name })));
      } catch (e) { study.shownMaps.delete(name); }
    }
    $('study-maps-empty').hidden = study.shownMaps.size > 0;
    renderReport(s.report);
  }

  // The report's rows (probes and areas) as a table of their scalar fields.
  function renderReport(report) {
    const out = $('study-report');
    const rows = [];
    for (const key of ['probes', 'areas']) {
      for (const r of (report && Array.isArray(report[key]) ? report[key] : [])) rows.push(Object.assign({ kind: key.slice(0, -1) }, r));
    }
    $('study-report-empty').hidden = rows.length > 0;
    if (!rows.length) { out.replaceChildren(); return; }
    const cols = [];
    for (const r of rows) for (const [k, v] of Object.entries(r)) if (v === null || typeof v !== 'object') if (!cols.includes(k)) cols.push(k);
    const cell = (v) => (typeof v === 'number' ? fmtNumber(v, 4) : (v === null || v === undefined ? '—' : String(v)));
    out.replaceChildren(el('table', { class: 'jobs', id: 'study-report-table' },
      el('thead', {}, el('tr', {}, ...cols.map((c) => el('th', { scope: 'col', text: c })))),
      el('tbody', {}, ...rows.map((r) => el('tr', {}, ...cols.map((c) => el('td', { text: cell(r[c]) })))))));
  }

  async function cancelStudy() {
    if (!study.id) return;
    try {
      await api('POST', '/v1/studies/' + encodeURIComponent(study.id) + '/cancel');
      loadStudyPage(study.id);
    } catch (e) {
      if (!authHint(e)) showBanner('Cancel failed: ' + e.message);
    }
  }

  // ---------- routing ----------
  function route() {
    const hash = location.hash || '#/';
    let m;
    closeListSubs();
    if (list.timer) { clearTimeout(list.timer); list.timer = null; }
    for (const v of document.querySelectorAll('.view')) v.hidden = true;
    for (const a of document.querySelectorAll('.top nav a')) a.removeAttribute('aria-current');
    closeStudyPage();
    if ((m = hash.match(/^#\/studies\/([0-9a-fA-F-]{8,})$/))) {
      closeJobPage();
      $('view-study').hidden = false;
      $('nav-studies').setAttribute('aria-current', 'page');
      document.title = 'Study ' + m[1].slice(0, 8) + ' — aerosph';
      loadModels().then(() => loadStudyPage(m[1]));
    } else if (hash === '#/studies') {
      closeJobPage();
      $('view-studies').hidden = false;
      $('nav-studies').setAttribute('aria-current', 'page');
      document.title = 'Studies — aerosph';
      loadStudies();
    } else if ((m = hash.match(/^#\/jobs\/([0-9a-fA-F-]{8,})$/))) {
      $('view-job').hidden = false;
      document.title = 'Job ' + m[1].slice(0, 8) + ' — aerosph';
      loadJobPage(m[1]);
    } else if (hash === '#/new') {
      closeJobPage();
      $('view-new').hidden = false;
      $('nav-new').setAttribute('aria-current', 'page');
      document.title = 'New job — aerosph';
      loadModels().then(scheduleEstimate);
      syncFormVisibility();
    } else {
      closeJobPage();
      $('view-jobs').hidden = false;
      $('nav-jobs').setAttribute('aria-current', 'page');
      document.title = 'Jobs — aerosph';
      list.rows.clear();
      loadJobs(false);
    }
  }

  function initToken() {
    const state = $('token-state');
    const show = () => { state.textContent = token() ? 'token set' : ''; };
    $('token-input').value = token();
    show();
    $('token-form').addEventListener('submit', (ev) => {
      ev.preventDefault();
      const v = $('token-input').value.trim();
      try {
        if (v) localStorage.setItem(TOKEN_KEY, v); else localStorage.removeItem(TOKEN_KEY);
      } catch (_) { state.textContent = 'cannot store the token in this browser'; return; }
      show();
      showBanner('');
      route();
    });
    $('token-clear').addEventListener('click', () => {
      try { localStorage.removeItem(TOKEN_KEY); } catch (_) { /* nothing stored */ }
      $('token-input').value = '';
      show();
      route();
    });
  }

  document.addEventListener('DOMContentLoaded', () => {
    initToken();
    $('filter-state').addEventListener('change', () => loadJobs(false));
    $('jobs-refresh').addEventListener('click', () => loadJobs(false));
    $('jobs-more').addEventListener('click', () => loadJobs(true));
    $('job-cancel').addEventListener('click', cancelJob);
    $('study-cancel').addEventListener('click', cancelStudy);
    $('new-form').addEventListener('submit', submitForm);
    for (const id of ['model-source', 'f-profile', 'f-resmode']) $(id).addEventListener('change', syncFormVisibility);
    $('new-form').addEventListener('input', scheduleEstimate);
    $('new-form').addEventListener('change', scheduleEstimate);
    window.addEventListener('hashchange', () => { route(); $('main').focus({ preventScroll: true }); });
    route();
  });
})();
