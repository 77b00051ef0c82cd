// The dashboard in a real headless browser (Debian's chromium, driven by playwright-core), against a real evod
// running a small walk job: the job list shows it running; the fitness plot gains points while it runs;
// pause in the page pauses the job; the champion's 3D canvas is not blank and changes between two frames of
// playback; the standalone HTML replay (evoctl replay --html) renders with no server and no network.
// Screenshots go to $EVO_SCREENSHOTS.
//
//   EVOD=build/bin/evod EVOCTL=build/bin/evoctl EVO_WEB_DIR=client/dashboard/web EVO_SCREENSHOTS=out \
//     node tests/dashboard/dashboard_e2e.mjs
// Exit code 0: every check passed; 1: one failed (it says which); 77: no browser here (a skip).
import { spawn, execFileSync } from 'node:child_process';
import { createRequire } from 'node:module';
import { existsSync, mkdirSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import assert from 'node:assert/strict';

const browserPath = process.env.EVO_CHROMIUM ?? '/usr/bin/chromium';
if (!existsSync(browserPath)) {
  console.log(`SKIPPED: no browser at ${browserPath} (deploy/install-deps.sh installs Debian's chromium)`);
  process.exit(77);
}
const require = createRequire(resolve(process.env.EVO_WEB_DIR, 'package.json'));
const { chromium } = require('playwright-core');
const evod = process.env.EVOD;
const evoctl = process.env.EVOCTL;
const shots = process.env.EVO_SCREENSHOTS;
mkdirSync(shots, { recursive: true });
const work = mkdtempSync(join(tmpdir(), 'evo-dashboard-e2e-'));
const children = [];

// Starts a program and resolves with the first match of `pattern` in its standard output.
function start(program, args, pattern) {
  const child = spawn(program, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  children.push(child);
  let out = '';
  let err = '';
  child.stderr.on('data', (d) => (err += d));
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`${program}: no "${pattern}" in 30 s; stderr:\n${err}`)), 30000);
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(pattern);
      if (m) {
        clearTimeout(timer);
        resolve(m);
      }
    });
    child.on('exit', (code) => reject(new Error(`${program} exited with ${code}; stderr:\n${err}`)));
  });
}

// Polls `probe` until it returns a truthy value, failing with `what` after `ms`.
async function until(what, probe, ms = 30000) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await probe();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 200));
  }
}

// The canvas's pixels in the page: how many distinct colours, and a hash of them.
const canvasPixels = (page) =>
  page.evaluate(() => {
    const source = document.querySelector('.viewer-canvas');
    const copy = document.createElement('canvas');
    copy.width = source.width;
    copy.height = source.height;
    const g = copy.getContext('2d');
    g.drawImage(source, 0, 0);
    const data = g.getImageData(0, 0, copy.width, copy.height).data;
    const colours = new Set();
    let hash = 0;
    for (let i = 0; i < data.length; i += 4) {
      const c = (data[i] << 16) | (data[i + 1] << 8) | data[i + 2];
      colours.add(c);
      hash = (hash * 31 + c) | 0;
    }
    return { colours: colours.size, hash, width: copy.width, height: copy.height };
  });

const launchOptions = {
  executablePath: browserPath,
  args: [
    '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
  ],
};

let browser;
try {
  const [, evodAddress] = await start(evod, ['--listen', '127.0.0.1:0', '--state-dir', join(work, 'state'),
    '--worker-threads', '1', '--checkpoint-every', '5', '--checkpoint-seconds', '0'], /listening on (\S+)/);
  const [, dashboard] = await start(evoctl, ['dashboard', '--server', evodAddress, '--listen', '127.0.0.1:0'],
    /dashboard: (http:\/\/\S+\/)/);
  const api = async (path, init) => {
    const r = await fetch(new URL(path, dashboard), init);
    const body = await r.json();
    if (!r.ok) throw new Error(`${path}: ${r.status} ${JSON.stringify(body)}`);
    return body;
  };
  // a small quadruped job that runs for a while
  const spec = {
    name: 'e2e-walker', task: 'walk', labels: { test: 'e2e' }, backend: 'cpu', threads: 1,
    walk: { robot: 'quadruped', hidden: 4, seconds: 1, actuation: 'position', fitness: 'walking' },
    es: { strategy: 'openai-es', population: 8 }, budget: { generations: 100000 },
  };
  const job = await api('/api/jobs', { method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ job: spec }) });
  const id = job.id;

  browser = await chromium.launch(launchOptions);
  const page = await browser.newPage({ viewport: { width: 1280, height: 1000 } });
  const failures = [];
  page.on('pageerror', (e) => failures.push(String(e)));

  // 1. the job list shows it running
  await page.goto(dashboard);
  const row = page.locator(`tr.job-row[data-id="${id}"]`);
  await until('the job row to say running', async () => (await row.count()) === 1 &&
    (await row.locator('td.state').textContent()) === 'running');
  await page.screenshot({ path: join(shots, 'jobs.png') });
  console.log(`ok: the job list shows ${id} running`);

  // 2. its fitness plot gains points while it runs
  await page.goto(`${dashboard}#/job/${id}`);
  const points = async () => Number((await page.locator('.plot').first().getAttribute('data-points')) ?? 0);
  const first = await until('the fitness plot to have points', async () => (await points()) || 0);
  const later = await until('the fitness plot to gain points', async () => {
    const n = await points();
    return n > first ? n : 0;
  });
  await page.screenshot({ path: join(shots, 'job.png'), fullPage: true });
  console.log(`ok: the fitness plot went from ${first} to ${later} points`);

  // 3. pause in the page pauses the job
  await page.locator('button.action-pause').click();
  await until('the job to be paused', async () => (await api(`/api/jobs/${id}`)).state === 'JOB_STATE_PAUSED');
  await until('the page to say paused', async () => (await page.locator('.state-badge').textContent()) === 'paused')
    .catch(async (e) => {
      throw new Error(`${e.message}: it says "${await page.locator('.state-badge').textContent()}", ` +
        `"${await page.locator('.message').textContent()}", "${await page.locator('.toolbar .status').last().textContent()}"`);
    });
  const pausedAt = (await api(`/api/jobs/${id}`)).generation;
  await new Promise((r) => setTimeout(r, 1000));
  assert.equal((await api(`/api/jobs/${id}`)).generation, pausedAt, 'a paused job went on');
  console.log(`ok: pause in the page paused the job at generation ${pausedAt}`);

  // 4. the champion walking: the canvas is not blank and changes between two frames of playback
  await page.locator('button.show-champion').click();
  await page.locator('.viewer-canvas').waitFor({ timeout: 60000 });
  // a slow replay from its start, with the page's controls
  await page.locator('select.viewer-speed').selectOption('0.25');
  await page.locator('input.viewer-scrub').fill('0');  // pauses at the first frame
  assert.equal(await page.locator('button.viewer-play').textContent(), 'play');
  await page.locator('button.viewer-play').click();
  await page.waitForTimeout(300);
  const a = await canvasPixels(page);
  const frameA = await page.evaluate(() => window.evoViewer.shownFrame);
  await page.waitForTimeout(500);
  const b = await canvasPixels(page);
  const frameB = await page.evaluate(() => window.evoViewer.shownFrame);
  await page.locator('.viewer').screenshot({ path: join(shots, 'champion.png') });
  assert.ok(a.colours > 20, `the 3D canvas looks blank: ${a.colours} colours in ${a.width}x${a.height}`);
  assert.notEqual(frameA, frameB, 'playback did not advance');
  assert.notEqual(a.hash, b.hash, `the canvas did not change between frames ${frameA} and ${frameB}`);
  console.log(`ok: the 3D canvas shows ${a.colours} colours and changed from frame ${frameA} to ${frameB}`);

  // 5. the standalone HTML replay renders with no server and no network
  const champion = join(work, 'champion.json');
  writeFileSync(champion, Buffer.from(await (await fetch(new URL(`/api/jobs/${id}/champion`, dashboard))).arrayBuffer()));
  const html = join(work, 'walker.html');
  execFileSync(evoctl, ['replay', champion, '--html', html]);
  const offline = await browser.newContext({ offline: true, viewport: { width: 1280, height: 900 } });
  const requests = [];
  await offline.route('**/*', (route) => {
    const url = route.request().url();
    if (url.startsWith('file:')) return route.continue();
    requests.push(url);
    return route.abort();
  });
  const alone = await offline.newPage();
  alone.on('pageerror', (e) => failures.push(String(e)));
  await alone.goto(`file://${html}`);
  await alone.locator('.viewer-canvas').waitFor();
  await alone.waitForTimeout(500);
  const c = await canvasPixels(alone);
  await alone.screenshot({ path: join(shots, 'replay-html.png'), fullPage: true });
  assert.ok(c.colours > 20, `the standalone replay looks blank: ${c.colours} colours`);
  assert.match(await alone.locator('pre.gait').textContent(), /walking check/);
  assert.deepEqual(requests, [], 'the standalone replay asked the network');
  console.log(`ok: the standalone replay renders offline (${c.colours} colours) with its gait report`);

  assert.deepEqual(failures, [], 'the page threw');
  await api(`/api/jobs/${id}/cancel`, { method: 'POST' });
  console.log(`PASSED; screenshots in ${shots}: jobs.png, job.png, champion.png, replay-html.png`);
} catch (e) {
  console.error(`FAILED: ${e.stack ?? e}`);
  process.exitCode = 1;
} finally {
  await browser?.close();
  for (const c of children) c.kill('SIGTERM');
  await new Promise((r) => setTimeout(r, 300));
  rmSync(work, { recursive: true, force: true });
}
