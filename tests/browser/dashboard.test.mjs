// End-to-end test of the dashboard in headless Debian Chromium.
//
// 1. writes the sample cube STL with `aerosph-worker geometry sample cube`;
// 2. starts `aerosph-server` on a free loopback port with one embedded worker
//    and a fresh data folder;
// 3. opens the dashboard, submits a small CPU job through the form
//    (cube upload, coarse spacing, small domain, short duration);
//    first an invalid one, which must be refused before the model is uploaded;
// 4. checks that the job page's progress bar moves, the job succeeds, a
//    slice image loads (naturalWidth > 0), the page names the model and
//    shows the run's summary, and the jobs list shows it done, by names;
// 5. opens the finished job's page afresh: its log (replayed by the server)
//    and its final state as the status;
// 6. on a second server without workers, plays the worker itself (claim, a
//    heartbeat whose eta_s disagrees with its progress) and checks that the
//    jobs list and the job page show one ETA, the one its progress implies;
// 7. on a third such server, completes a job with a known
//    `tracers/zones.json` and summary `tracers[]`: the job page charts one
//    line per zone, ending at its last count, and lists the rows;
// 8. saves screenshots under tests/out/ and fails on any page error.
//
// Environment: AEROSPH_SERVER_BIN, AEROSPH_WORKER_BIN, AEROSPH_CHROMIUM (set
// by run.sh), AEROSPH_TEST_OUT (screenshot folder), AEROSPH_BROWSER_DURATION_S
// (simulated seconds, default 3), AEROSPH_BROWSER_TIMEOUT_S (default 600),
// AEROSPH_BROWSER_ASSETS (a folder with index.html, app.js and app.css served
// instead of the binary's: runs this test against another version of the page).
// Run without what it needs (playwright-core, the Chromium binary), it fails;
// run.sh decides whether a missing prerequisite is a skip or a failure.

import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, rmSync, mkdirSync, writeFileSync, readFileSync, createWriteStream, accessSync, constants } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import net from 'node:net';

const serverBin = process.env.AEROSPH_SERVER_BIN;
const workerBin = process.env.AEROSPH_WORKER_BIN;
const chromiumBin = process.env.AEROSPH_CHROMIUM || '/usr/bin/chromium';
const outDir = process.env.AEROSPH_TEST_OUT || join(process.cwd(), 'tests', 'out');
const durationS = Number(process.env.AEROSPH_BROWSER_DURATION_S || '3');
const timeoutS = Number(process.env.AEROSPH_BROWSER_TIMEOUT_S || '600');
const assetsDir = process.env.AEROSPH_BROWSER_ASSETS || '';
if (!serverBin || !workerBin) {
  console.error('AEROSPH_SERVER_BIN and AEROSPH_WORKER_BIN must name the built binaries (tests/browser/run.sh sets them)');
  process.exit(2);
}
try {
  accessSync(chromiumBin, constants.X_OK);
} catch (e) {
  console.error(`[browser] FAIL: no Chromium to drive at ${chromiumBin} (${e.code}); tests/browser/run.sh installs it`);
  process.exit(1);
}
let chromium;
try {
  ({ chromium } = await import('playwright-core'));
} catch (e) {
  console.error('[browser] FAIL: playwright-core cannot be loaded (' + e.message + '); tests/browser/run.sh installs it');
  process.exit(1);
}
mkdirSync(outDir, { recursive: true });

const log = (...a) => console.log('[browser]', ...a);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.unref();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

async function waitHealthy(base, proc, seconds) {
  const until = Date.now() + seconds * 1000;
  while (Date.now() < until) {
    if (proc.exitCode !== null) throw new Error('server exited early with code ' + proc.exitCode);
    try {
      const res = await fetch(base + '/healthz');
      if (res.ok) return;
    } catch (_) { /* not listening yet */ }
    await sleep(200);
  }
  throw new Error('server not healthy after ' + seconds + ' s');
}

// AEROSPH_BROWSER_KEEP_GOING=1 (with AEROSPH_BROWSER_ASSETS, to show which
// checks an older page fails): a failed check or section is recorded and the
// run goes on; the test still fails at the end, listing them all.
const keepGoing = /^(1|true|yes)$/i.test(process.env.AEROSPH_BROWSER_KEEP_GOING || '');
const failures = [];

function check(ok, message) {
  if (ok) return;
  if (!keepGoing) throw new Error(message);
  failures.push(message);
  console.error('[browser] CHECK FAILED:', message);
}

async function section(name, fn) {
  try {
    await fn();
  } catch (e) {
    if (!keepGoing) throw e;
    failures.push(name + ': ' + e.message);
    console.error('[browser] SECTION FAILED:', name + ':', e.message);
  }
}

const UUID = /[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}/i;

// "1 h 02 min", "3 min 05 s", "42 s" (the page's fmtDuration) → seconds.
function parseDuration(text) {
  const t = (text || '').trim();
  let m;
  if ((m = t.match(/^(\d+) h (\d+) min$/))) return 3600 * m[1] + 60 * m[2];
  if ((m = t.match(/^(\d+) min (\d+) s$/))) return 60 * m[1] + Number(m[2]);
  if ((m = t.match(/^(\d+) s$/))) return Number(m[1]);
  return NaN;
}

async function startServer(name, args) {
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const serverLog = createWriteStream(join(outDir, `browser-${name}.log`));
  const proc = spawn(serverBin, ['--listen', `127.0.0.1:${port}`, ...args], {
    stdio: ['ignore', 'pipe', 'pipe'],
    env: Object.assign({}, process.env, { RUST_LOG: process.env.RUST_LOG || 'info' }),
  });
  proc.stdout.pipe(serverLog);
  proc.stderr.pipe(serverLog);
  servers.push(proc);
  await waitHealthy(base, proc, 60);
  log(name, 'up at', base);
  return base;
}

async function getJson(url, init) {
  const res = await fetch(url, init);
  const text = await res.text();
  if (!res.ok) throw new Error(`${init && init.method || 'GET'} ${url} → ${res.status} ${text}`);
  return text ? JSON.parse(text) : null;
}

async function facts(page, selector) {
  return page.$$eval(selector + ' > div', (ds) => Object.fromEntries(ds.map((d) =>
    [d.querySelector('dt').textContent.trim(), d.querySelector('dd').textContent.trim()])));
}

// The bounding box of a binary STL, as the test reads it.
function stlBox(file) {
  const b = readFileSync(file);
  const n = b.readUInt32LE(80);
  const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
  for (let t = 0; t < n; t++) {
    for (let v = 0; v < 9; v++) {
      const x = b.readFloatLE(84 + 50 * t + 12 + 4 * v), k = v % 3;
      min[k] = Math.min(min[k], x);
      max[k] = Math.max(max[k], x);
    }
  }
  return { min, max };
}

// The form's estimate, before anything is uploaded: shown for the defaults
// (which must finish in minutes on a CPU), from the file's own bounding box
// in the chosen units, redone as the form changes, and a bad value refused
// next to its field.
async function checkEstimate(page, cube) {
  // The estimate the page asks for after `action`: its status and body.
  const estimateAfter = async (action) => {
    const resp = page.waitForResponse((r) => r.url().endsWith('/v1/jobs/estimate'), { timeout: 30000 });
    await action();
    const r = await resp;
    await sleep(300);
    return { status: r.status(), body: JSON.parse(r.request().postData() || '{}') };
  };
  const steps = async () => Number(((await facts(page, '#estimate-facts')).Steps || '').replace(/[^0-9]/g, ''));
  const first = await estimateAfter(() => page.dispatchEvent('#stl-file', 'change'));
  await page.waitForSelector('#estimate:not([hidden]) #est-steps', { timeout: 30000 });
  const shown = await facts(page, '#estimate-facts');
  log('estimate of the defaults:', JSON.stringify(shown));
  for (const k of ['Particles', 'Memory', 'Steps', 'Flow-throughs', 'Wall time, CPU']) {
    check(/\d/.test(shown[k] || ''), `the estimate shows no ${k}: ${JSON.stringify(shown)}`);
  }
  const cpu = parseDuration(shown['Wall time, CPU']);
  check(cpu <= 15 * 60, `the form's defaults would run ${shown['Wall time, CPU']} on a CPU (more than 15 min)`);
  const warnings = await page.$$eval('#estimate-warnings li', (ls) => ls.map((l) => l.dataset.code));
  check(warnings.includes('short_run'), 'the estimate shows no short-run warning for 10 s of a cube: ' + warnings.join(', '));
  const box = stlBox(cube);
  const close = (a, b) => Array.isArray(a) && a.every((v, i) => Math.abs(v - b[i]) < 1e-4);
  const sent = first.body;
  check(!sent.model_id && sent.model_bbox_m && close(sent.model_bbox_m.min, box.min) && close(sent.model_bbox_m.max, box.max),
    `the estimate was not asked with the file's bounding box ${JSON.stringify(box)}: ${JSON.stringify(sent.model_bbox_m)}`);
  const cm = await estimateAfter(() => page.selectOption('#model-units', 'cm'));
  check(cm.body.model_bbox_m && close(cm.body.model_bbox_m.max, box.max.map((v) => v / 100)),
    'in cm the estimate\'s bounding box is not the file\'s / 100: ' + JSON.stringify(cm.body.model_bbox_m));
  await estimateAfter(() => page.selectOption('#model-units', 'm'));
  const steps10 = await steps();
  await estimateAfter(() => page.fill('#f-duration', '20'));
  const steps20 = await steps();
  log('estimated steps for 10 s and 20 s:', steps10, steps20);
  check(steps20 > 1.5 * steps10, `the estimate did not follow the duration: ${steps10} steps for 10 s, ${steps20} for 20 s`);
  const bad = await estimateAfter(() => page.fill('#f-speed', '-5'));
  check(bad.status === 422, 'the estimate of a wind speed of -5 answered ' + bad.status);
  const next = await page.$('#f-speed + .field-error');
  check(next && /\S/.test(await next.textContent()), 'a wind speed of -5 is not refused next to its field while typing');
  await page.screenshot({ path: join(outDir, 'dashboard-estimate.png'), fullPage: true });
  await estimateAfter(() => page.fill('#f-speed', '10'));
  check(!(await page.$('#f-speed + .field-error')), 'the speed field stays marked after it was corrected');
}

// A second server without workers; the test is its worker. The heartbeat says
// half the simulated time is done but an eta_s of 27 min (the worker's rate
// of its last half second, as after a snapshot write): the list and the job
// page must show one ETA, the one the progress implies (about the wall time
// so far), whichever view the user looks at.
async function checkOneEta(watchErrors) {
  const token = 'browser-test-worker-token-0123456789';
  const base = await startServer('eta-server', ['--data-dir', join(work, 'data-eta'), '--workers', '0', '--worker-token', token]);
  const cube = readFileSync(join(work, 'cube.stl'));
  const model = await getJson(base + '/v1/models?name=eta-cube', { method: 'POST', body: cube, headers: { 'content-type': 'application/octet-stream' } });
  const job = await getJson(base + '/v1/jobs', { method: 'POST', headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ model_id: model.id, wind: { speed_m_s: 8, direction_deg: 270 }, duration_s: 3 }) });
  const worker = { 'content-type': 'application/json', authorization: 'Bearer ' + token };
  const claim = await getJson(base + '/v1/worker/claim?wait_s=5', { method: 'POST', headers: worker,
    body: JSON.stringify({ worker_id: 'browser-test/0', backends: ['cpu'] }) });
  check(claim && claim.job.id === job.id, 'the test worker did not claim its job');
  await sleep(4000);
  await getJson(base + `/v1/worker/jobs/${job.id}/heartbeat`, { method: 'POST', headers: worker,
    body: JSON.stringify({ lease_token: claim.lease_token, progress: { step: 100, sim_time_s: 1.5, duration_s: 3, fraction: 0.5,
      particles: 1000, steps_per_s: 25, eta_s: 1620, message: 'time stepping' } }) });

  const listPage = await context.newPage();
  watchErrors(listPage);
  const jobPage = await context.newPage();
  watchErrors(jobPage);
  await listPage.goto(base + '/#/');
  await jobPage.goto(base + '/#/jobs/' + job.id);
  const row = listPage.locator(`tr[data-job-id="${job.id}"]`);
  await row.waitFor({ timeout: 30000 });
  await listPage.waitForFunction((id) => /\d/.test(document.querySelector(`tr[data-job-id="${id}"] .c-eta`).textContent), job.id, { timeout: 30000 });
  await jobPage.waitForFunction(() => { const d = document.querySelector('#fact-eta') || [...document.querySelectorAll('#job-facts dt')].find((t) => t.textContent === 'ETA'); return d && /\d/.test(d.closest('div').querySelector('dd').textContent); }, null, { timeout: 30000 });
  const listEta = (await row.locator('.c-eta').textContent()).trim();
  const pageEta = (await facts(jobPage, '#job-facts')).ETA;
  const started = new Date((await getJson(base + '/v1/jobs/' + job.id)).started_at).getTime();
  const elapsed = (Date.now() - started) / 1000;
  log(`ETA: list "${listEta}", job page "${pageEta}"; ${elapsed.toFixed(1)} s since start at half the simulated time; the worker's eta_s 1620 s`);
  const [a, b] = [parseDuration(listEta), parseDuration(pageEta)];
  check(isFinite(a) && isFinite(b) && Math.abs(a - b) <= 2, `the list (${listEta}) and the job page (${pageEta}) disagree on the ETA`);
  check(Math.abs(b - elapsed) <= Math.max(4, 0.25 * elapsed),
    `the ETA ${pageEta} is not what the progress implies (half done after ${elapsed.toFixed(0)} s: about ${elapsed.toFixed(0)} s to go)`);
  const rowText = await row.innerText();
  check(/eta-cube, 8 m\/s from 270°/.test(rowText), 'an unnamed job is not listed by its model and wind: ' + rowText);
  check(!UUID.test(rowText), 'the jobs list shows a UUID: ' + rowText);
  await listPage.screenshot({ path: join(outDir, 'dashboard-eta-list.png'), fullPage: true });
  await jobPage.screenshot({ path: join(outDir, 'dashboard-eta-job.png'), fullPage: true });
  await listPage.close();
  await jobPage.close();
}

// A third server without workers; the test is its worker: a job completed
// with a known zone series and summary tracers[]. The job page must chart
// one line per zone through every record, ending at its last count, and
// list the summary's rows.
async function checkZones(watchErrors) {
  const token = 'browser-test-worker-token-0123456789';
  const base = await startServer('zones-server', ['--data-dir', join(work, 'data-zones'), '--workers', '0', '--worker-token', token]);
  const cube = readFileSync(join(work, 'cube.stl'));
  const model = await getJson(base + '/v1/models?name=zones-cube', { method: 'POST', body: cube, headers: { 'content-type': 'application/octet-stream' } });
  const job = await getJson(base + '/v1/jobs', { method: 'POST', headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ model_id: model.id, wind: { speed_m_s: 8, direction_deg: 270 }, duration_s: 3 }) });
  const worker = { 'content-type': 'application/json', authorization: 'Bearer ' + token };
  const claim = await getJson(base + '/v1/worker/claim?wait_s=5', { method: 'POST', headers: worker,
    body: JSON.stringify({ worker_id: 'browser-test/zones', backends: ['cpu'] }) });
  check(claim && claim.job.id === job.id, 'the test worker did not claim its job');
  const at = (t, lee, inside) => ({ sim_time_s: t, zones: [{ zone: 'lee', count: lee, by_release: [lee] }, { zone: 'inside', count: inside, by_release: [inside] }] });
  const series = { releases: ['midges'], zones: ['lee', 'inside'], records: [at(1, 4, 0), at(2, 9, 1), at(3, 7, 1)] };
  const put = await fetch(base + `/v1/worker/jobs/${job.id}/artifacts/tracers/zones.json`, { method: 'PUT',
    headers: { authorization: 'Bearer ' + token, 'x-lease-token': claim.lease_token }, body: JSON.stringify(series) });
  check(put.status === 201, 'tracers/zones.json upload answered ' + put.status);
  const row = (zone, entered) => ({ release: 'midges', zone, entered, fraction_entered: entered / 100,
    first_arrival_s: 1, mean_residence_s: 0.5, deposited: 0, left: 0 });
  await getJson(base + `/v1/worker/jobs/${job.id}/complete`, { method: 'POST', headers: worker,
    body: JSON.stringify({ lease_token: claim.lease_token, summary: { tracers: [row('lee', 12), row('inside', 1)] } }) });

  const jobPage = await context.newPage();
  watchErrors(jobPage);
  await jobPage.goto(base + '/#/jobs/' + job.id);
  await jobPage.waitForSelector('#job-tracers-section:not([hidden]) #job-tracers polyline.zone-series', { timeout: 30000 });
  const lines = await jobPage.$$eval('#job-tracers polyline.zone-series', (ls) => ls.map((l) =>
    [l.getAttribute('data-zone'), l.getAttribute('data-last'), l.getAttribute('points').trim().split(/\s+/).length]));
  log('zone lines:', JSON.stringify(lines));
  check(JSON.stringify(lines) === JSON.stringify([['lee', '7', 3], ['inside', '1', 3]]),
    'the job page does not chart one line per zone through every record: ' + JSON.stringify(lines));
  await jobPage.waitForSelector('#job-tracers-table:not([hidden]) #job-tracers-rows tr', { timeout: 30000 });
  const rows = await jobPage.$$eval('#job-tracers-rows tr', (trs) => trs.map((tr) => [...tr.children].map((td) => td.textContent.trim())));
  log('tracer rows:', JSON.stringify(rows));
  check(rows.length === 2 && rows[0][0] === 'midges' && rows[0][1] === 'lee' && rows[0][2] === '12' && rows[1][1] === 'inside',
    'the job page does not list the summary\'s tracers[] rows: ' + JSON.stringify(rows));
  await jobPage.screenshot({ path: join(outDir, 'dashboard-zones.png'), fullPage: true });
  await jobPage.close();
}

const work = mkdtempSync(join(tmpdir(), 'aerosph-browser-'));
const servers = [];
let context = null;
let failed = false;

try {
  const cube = join(work, 'cube.stl');
  execFileSync(workerBin, ['geometry', 'sample', 'cube', '--edge', '10', '--out', cube], { stdio: 'inherit' });

  const base = await startServer('server', ['--data-dir', join(work, 'data'), '--workers', '1']);

  const profile = join(work, 'chromium-profile');
  context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumBin,
    headless: true,
    viewport: { width: 1366, height: 900 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  if (assetsDir) {
    const files = { '/': ['index.html', 'text/html'], '/assets/app.js': ['app.js', 'text/javascript'], '/assets/app.css': ['app.css', 'text/css'] };
    await context.route((url) => Object.hasOwn(files, url.pathname), (route) => {
      const [file, type] = files[new URL(route.request().url()).pathname];
      route.fulfill({ status: 200, contentType: type, body: readFileSync(join(assetsDir, file)) });
    });
    log('serving the page from', assetsDir);
  }
  const page = context.pages()[0] || await context.newPage();
  const pageErrors = [];
  const watchErrors = (p) => {
    p.on('pageerror', (e) => pageErrors.push('pageerror: ' + e.message));
    p.on('console', (m) => {
      // A refused submit or estimate is an answer the page shows, not a page error.
      if (m.type() === 'error' && !/status of 4(04|05|22)/.test(m.text())) pageErrors.push('console: ' + m.text());
    });
  };
  watchErrors(page);

  // --- the form ---
  await page.goto(base + '/#/new');
  await page.waitForSelector('#new-form');
  await page.setInputFiles('#stl-file', cube);
  await section('live estimate', () => checkEstimate(page, cube));
  await page.fill('#model-name', 'browser-test-cube');
  await page.fill('#f-name', 'browser test: cube, 8 m/s from the west');
  await page.fill('#f-speed', '8');
  await page.fill('#f-direction', '270');
  await page.selectOption('#f-profile', 'uniform');
  await page.selectOption('#f-resmode', 'spacing');
  await page.fill('#f-spacing', '2.5');
  await page.fill('#f-duration', String(durationS));
  await page.fill('#f-upstream', '20');
  await page.fill('#f-downstream', '40');
  await page.fill('#f-lateral', '20');
  await page.fill('#f-height', '30');
  await page.fill('#f-interval', String(durationS / 3));
  await page.fill('#f-heights', '2, 5');
  await page.fill('#f-vslices', 'y:0');
  await page.fill('#f-stride', '4');
  await page.fill('#f-probes', 'upwind -15 0 2\nwake 10 0 2');
  await page.selectOption('#f-backend', 'cpu');
  await page.screenshot({ path: join(outDir, 'dashboard-form.png'), fullPage: true });

  // --- a refused submit uploads nothing ---
  await section('refused submit', async () => {
    await page.fill('#f-duration', '-1');
    await page.click('#submit-job');
    await page.waitForSelector('#form-errors li', { timeout: 30000 });
    log('duration -1 refused:', await page.textContent('#form-errors'));
    const models = await getJson(base + '/v1/models');
    check(models.models.length === 0,
      'a refused submit uploaded the model anyway: ' + models.models.map((m) => m.name).join(', '));
    const next = await page.$('#f-duration + .field-error');
    check(next && /greater than 0/.test(await next.textContent()), 'no error next to the duration field after submitting duration -1');
    check(await page.getAttribute('#f-duration', 'aria-invalid') === 'true', 'the duration field is not marked invalid');
  });
  await page.fill('#f-duration', String(durationS));

  // Submit from the keyboard: the form must be usable without a mouse.
  await page.focus('#submit-job');
  await page.keyboard.press('Enter');
  await page.waitForURL(/#\/jobs\/[0-9a-f-]+$/, { timeout: 60000 }).catch(async (e) => {
    const errs = await page.textContent('#form-errors');
    throw new Error('no job page after submit: ' + e.message + ' — form errors: ' + errs);
  });
  const jobId = page.url().split('/').pop();
  log('job submitted', jobId);

  // --- progress moves, job succeeds ---
  const seen = [];
  const until = Date.now() + timeoutS * 1000;
  let state = '';
  while (Date.now() < until) {
    const [now, st] = await page.evaluate(() => [
      Number(document.querySelector('#job-progress').getAttribute('aria-valuenow')),
      document.querySelector('#job-state').textContent.trim(),
    ]);
    if (!seen.length || seen[seen.length - 1] !== now) seen.push(now);
    state = st;
    if (['succeeded', 'failed', 'cancelled'].includes(state)) break;
    await sleep(250);
  }
  log('progress values seen:', seen.join(' → '), '| final state:', state);
  if (state !== 'succeeded') {
    const err = await page.textContent('#job-error');
    await page.screenshot({ path: join(outDir, 'dashboard-job-failed.png'), fullPage: true });
    throw new Error(`job ended as "${state}" (${err})`);
  }
  const intermediate = seen.filter((v) => v > 0 && v < 100);
  if (!intermediate.length) throw new Error('the progress bar never showed a value between 0 and 100 %: ' + seen.join(', '));
  for (let i = 1; i < seen.length; i++) {
    if (seen[i] < seen[i - 1]) throw new Error('the progress bar went backwards: ' + seen.join(', '));
  }
  await page.waitForFunction(() => document.querySelector('#job-progress').getAttribute('aria-valuenow') === '100.0', null, { timeout: 30000 });

  // --- a slice image loads ---
  await page.waitForFunction(() => {
    const imgs = [...document.querySelectorAll('#job-slices img')];
    return imgs.some((i) => i.complete && i.naturalWidth > 0);
  }, null, { timeout: 60000 });
  const slices = await page.evaluate(() => [...document.querySelectorAll('#job-slices img')]
    .map((i) => ({ artifact: i.dataset.artifact, w: i.naturalWidth, h: i.naturalHeight })));
  log('slice images:', JSON.stringify(slices));
  if (!slices.some((s) => s.w > 0 && /^slices\//.test(s.artifact || ''))) throw new Error('no slice image with naturalWidth > 0');
  const artifacts = await page.$$eval('#job-artifacts a', (as) => as.map((a) => a.textContent));
  log('artifacts listed:', artifacts.length);
  if (!artifacts.some((n) => n === 'result.mcap')) throw new Error('result.mcap is not listed: ' + artifacts.join(', '));
  if (await page.isEnabled('#job-cancel')) throw new Error('cancel stays enabled on a finished job');

  // --- the job page names the model and shows the run's summary ---
  await section('job page: model name and summary', async () => {
    const jobFacts = await facts(page, '#job-facts');
    log('job facts:', JSON.stringify(jobFacts));
    check(jobFacts.Model === 'browser-test-cube', 'the job page shows the model as "' + jobFacts.Model + '", not by its name');
    const apiJob = await getJson(base + '/v1/jobs/' + jobId);
    const sum = apiJob.summary;
    check(sum && sum.steps > 0, 'the finished job has no summary in the API: ' + JSON.stringify(sum));
    const shown = await page.waitForSelector('#job-summary-section:not([hidden]) #job-summary > div', { timeout: 30000 })
      .then(() => true, () => false);
    check(shown, 'the job page shows no summary of the run');
    const summary = await facts(page, '#job-summary');
    log('summary shown:', JSON.stringify(summary));
    const digits = (t) => Number(String(t || '').replace(/[^0-9]/g, ''));
    check(digits(summary.Steps) === sum.steps, `summary Steps "${summary.Steps}" ≠ ${sum.steps}`);
    check(digits((summary.Particles || '').split('(')[0]) === sum.particles, `summary Particles "${summary.Particles}" ≠ ${sum.particles}`);
    check(/\d/.test(summary['Simulated time'] || ''), 'no simulated time in the summary');
    check(parseDuration(summary['Wall time']) === Math.round(sum.wall_s), `summary Wall time "${summary['Wall time']}" ≠ ${sum.wall_s} s`);
    check(Object.keys(summary).some((k) => /^Speed ratio/.test(k)), 'no speed ratio in the summary: ' + Object.keys(summary).join(', '));
  });
  await page.screenshot({ path: join(outDir, 'dashboard-job.png'), fullPage: true });

  // --- the finished job's page, opened afresh: its log and its final state ---
  await page.goto(base + '/#/');
  await page.goto(base + '/#/jobs/' + jobId);
  await section('finished job opened afresh', async () => {
    await page.waitForFunction(() => [...document.querySelectorAll('#job-log li')].some((li) => /state: succeeded/.test(li.textContent)),
      null, { timeout: 30000 }).catch(() => {});
    await page.waitForSelector('#job-facts > div', { timeout: 30000 });
    const logLines = await page.$$eval('#job-log li', (ls) => ls.map((l) => l.textContent));
    log('log of the finished job:', logLines.length, 'lines');
    check(logLines.some((l) => /state: succeeded/.test(l)), 'the finished job\'s log, opened afresh, lacks "state: succeeded": [' + logLines.join(' | ') + ']');
    check(logLines.some((l) => /state: queued/.test(l)) && logLines.some((l) => /state: running/.test(l)),
      'the replayed log lacks the job\'s states: ' + logLines.join(' | '));
    check(logLines.some((l) => /tunnel: \d+ particles/.test(l)), 'the replayed log lacks the worker\'s lines: ' + logLines.join(' | '));
    const reopened = await facts(page, '#job-facts');
    check(reopened.Status === 'succeeded', `the finished job's status reads "${reopened.Status}", not its state`);
  });
  await page.screenshot({ path: join(outDir, 'dashboard-job-reopened.png'), fullPage: true });

  // --- the jobs list shows it done ---
  await page.goto(base + '/#/');
  const row = page.locator(`tr[data-job-id="${jobId}"]`);
  await row.waitFor({ timeout: 30000 });
  const rowState = (await row.locator('.state').textContent()).trim();
  const rowPct = await row.locator('.progress').getAttribute('aria-valuenow');
  log('jobs list row:', rowState, rowPct);
  if (rowState !== 'succeeded' || rowPct !== '100.0') throw new Error(`jobs list shows ${rowState} ${rowPct}`);
  await section('jobs list: names', async () => {
    const rowText = await row.innerText();
    const modelCell = await row.locator('.c-model').count() ? (await row.locator('.c-model').textContent()).trim() : null;
    check(modelCell === 'browser-test-cube', 'the jobs list does not name the model: ' + rowText);
    check(!UUID.test(rowText), 'the jobs list shows a UUID: ' + rowText);
  });
  await page.screenshot({ path: join(outDir, 'dashboard-jobs.png'), fullPage: true });

  await section('one ETA', () => checkOneEta(watchErrors));
  await section('tracers in zones', () => checkZones(watchErrors));
  if (failures.length) throw new Error(failures.length + ' checks failed:\n  ' + failures.join('\n  '));

  if (pageErrors.length) throw new Error('page errors:\n' + pageErrors.join('\n'));
  writeFileSync(join(outDir, 'browser-result.json'), JSON.stringify({ job: jobId, progress_seen: seen, slices, ok: true }, null, 2));
  log('PASS — screenshots in', outDir);
} catch (e) {
  failed = true;
  console.error('[browser] FAIL:', e && e.stack ? e.stack : e);
} finally {
  if (context) await context.close().catch(() => {});
  for (const server of servers) {
    if (server.exitCode !== null) continue;
    server.kill('SIGTERM');
    await new Promise((r) => { const t = setTimeout(r, 5000); server.once('exit', () => { clearTimeout(t); r(); }); });
    if (server.exitCode === null) server.kill('SIGKILL');
  }
  rmSync(work, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
