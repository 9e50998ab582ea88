// Real-browser test of `smcmr view` (Debian's chromium driven by playwright-core).
// Run by ../../browser_test.sh, which installs what it needs. Environment:
//   SMCMR_BIN   the smcmr binary
//   FIXTURE     a small mesh (fixtures/dumbbell.ply): every check but the latency
//   BIG_MESH    the largest benchmark mesh, or empty to skip the latency measurement
//   CACHE_DIR   step-1 cache folder
//   SCREENSHOT  where to save the page's picture (docs/viewer.png)
//   LATENCY_BUDGET_MS  the median K change must be under this (default 150)
// Exits non-zero on the first failed check; prints the measured K-change latencies.
import { spawn } from 'node:child_process';
import { mkdtempSync, readdirSync, rmSync, writeFileSync } from 'node:fs';
import net from 'node:net';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { PNG } from 'pngjs';

const env = process.env;
const BIN = env.SMCMR_BIN;
const BUDGET = Number(env.LATENCY_BUDGET_MS || 150);
let passed = 0;
let failed = 0;

function check(ok, what) {
  if (ok) {
    passed++;
    console.log(`ok: ${what}`);
  } else {
    failed++;
    console.log(`FAIL: ${what}`);
  }
}

// starts `smcmr view`, resolves with { proc, url } once it prints its address
function startView(args) {
  return new Promise((resolve, reject) => {
    const proc = spawn(BIN, ['view', '--no-open', '--cache', env.CACHE_DIR, ...args], {
      stdio: ['ignore', 'pipe', 'pipe'],
    });
    let out = '';
    let err = '';
    const timer = setTimeout(() => reject(new Error(`no address after 600 s: ${err}`)), 600_000);
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:\d+\/\?t=[0-9a-f]{64}/);
      if (m) {
        clearTimeout(timer);
        resolve({ proc, url: m[0] });
      }
    });
    proc.stderr.on('data', (d) => {
      err += d;
    });
    proc.on('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`smcmr view exited with ${code}: ${err.trim()}`));
    });
  });
}

// stops it with SIGINT (Ctrl-C) and resolves with its exit code
function stopView(proc) {
  return new Promise((resolve) => {
    proc.removeAllListeners('exit');
    const timer = setTimeout(() => {
      proc.kill('SIGKILL');
      resolve('timeout');
    }, 15_000);
    proc.on('exit', (code) => {
      clearTimeout(timer);
      resolve(code);
    });
    proc.kill('SIGINT');
  });
}

// one raw HTTP request (the exact target, no URL normalisation); resolves with the status
function rawStatus(url, target) {
  const { hostname, port } = new URL(url);
  return new Promise((resolve, reject) => {
    const s = net.connect(Number(port), hostname, () => {
      s.write(`GET ${target} HTTP/1.1\r\nHost: ${hostname}:${port}\r\n\r\n`);
    });
    let data = '';
    s.on('data', (d) => {
      data += d;
    });
    s.on('end', () => resolve(Number(data.split(' ')[1])));
    s.on('error', reject);
  });
}

// distinct colours of the mesh in a PNG (white background left out), each on at least
// `minShare` of the mesh's pixels
function distinctColours(png, minShare = 0.002) {
  const img = PNG.sync.read(png);
  const counts = new Map();
  let mesh = 0;
  for (let i = 0; i < img.data.length; i += 4) {
    const [r, g, b] = [img.data[i], img.data[i + 1], img.data[i + 2]];
    if (r === 255 && g === 255 && b === 255) continue;
    mesh++;
    const key = (r << 16) | (g << 8) | b;
    counts.set(key, (counts.get(key) || 0) + 1);
  }
  return [...counts.values()].filter((c) => c >= minShare * mesh).length;
}

async function waitIdle(page) {
  await page.waitForFunction(() => window.smcmrState && window.smcmrState.ready && !window.smcmrState.busy, null, {
    timeout: 600_000,
  });
}

// moves the K slider to k as a person would (an input event) and waits for the colours
async function setK(page, k) {
  const before = await page.evaluate(() => window.smcmrState.latencies.length);
  await page.evaluate((k) => {
    const s = document.getElementById('k');
    s.value = String(k);
    s.dispatchEvent(new Event('input', { bubbles: true }));
  }, k);
  await page.waitForFunction((n) => window.smcmrState.latencies.length > n && !window.smcmrState.busy, before);
  return page.evaluate(() => ({ ...window.smcmrState, legend: undefined }));
}

async function select(page, id, value) {
  await page.selectOption(`#${id}`, value);
  await waitIdle(page);
}

const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.floor(s.length / 2)];
};

const userData = mkdtempSync(join(tmpdir(), 'smcmr-chromium-'));
const browser = await chromium.launchPersistentContext(userData, {
  executablePath: '/usr/bin/chromium',
  headless: true,
  viewport: { width: 1100, height: 700 },
  args: [
    '--headless',
    '--no-sandbox',
    '--disable-gpu',
    '--disable-quic',
    '--no-first-run',
    '--disable-background-networking',
    '--disable-component-update',
    '--disable-sync',
  ],
});
const procs = [];
try {
  // ---- the fixture: safety, K slider, screenshot colours, feature switch, heat map ----
  // the fixture in spectral mode with clean-up k and no crease refinement (which may empty
  // a part): its part count follows K exactly
  const fx = await startView([env.FIXTURE, '--feature', 'spectral', '--cleanup', 'k', '--refine', 'none']);
  procs.push(fx.proc);
  const base = new URL(fx.url);
  const tok = base.searchParams.get('t');
  check((await rawStatus(fx.url, '/')) === 403, 'the page without the token is 403');
  check((await rawStatus(fx.url, `/api/meta?t=${'0'.repeat(64)}`)) === 403, 'a wrong token is 403');
  check((await rawStatus(fx.url, '/../../etc/passwd')) === 403, '/../../etc/passwd is refused (403)');
  check((await rawStatus(fx.url, `/../../etc/passwd?t=${tok}`)) === 404, '/../../etc/passwd with the token is 404');
  check((await rawStatus(fx.url, `/%2e%2e/%2e%2e/etc/passwd?t=${tok}`)) === 404, '%2e%2e traversal is 404');
  check((await rawStatus(fx.url, `/api/mesh?t=${tok}&mesh=1`)) === 400, 'a mesh index out of range is 400');
  check((await rawStatus(fx.url, `/api/mesh?t=${tok}&mesh=0`)) === 200, 'mesh 0 with the token is 200');

  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(`${fx.url}&flat=1`);
  await waitIdle(page);
  check((await page.evaluate(() => window.smcmrState.error)) === null, 'the page loaded without error');
  await select(page, 'cleanup', 'k'); // at most K parts, so the count is K exactly
  const canvas = page.locator('#view canvas');
  for (const k of [2, 3, 4, 5, 3]) {
    const s = await setK(page, k);
    const colours = distinctColours(await canvas.screenshot());
    console.log(`fixture K = ${k}: ${s.parts} parts, ${colours} colours on screen, ${s.lastLatencyMs.toFixed(1)} ms`);
    check(s.parts === k, `K = ${k}: the page has ${k} parts`);
    check(colours === k, `K = ${k}: the screenshot has ${k} part colours`);
  }
  const fixtureLat = await page.evaluate(() => window.smcmrState.latencies.slice(-5));
  await select(page, 'feature', 'sdf');
  const sdf = await setK(page, 3);
  check(sdf.feature === 'sdf' && sdf.method === 'dp' && sdf.parts === 3, `sdf, dp, K = 3: ${sdf.parts} parts`);
  await select(page, 'colour', 'u');
  check(distinctColours(await canvas.screenshot(), 0) > 8, 'the u* heat map has many colours');
  await select(page, 'colour', 'parts');
  const dl = await page.evaluate(async () => {
    const r = await fetch(document.getElementById('dl-seg').href);
    return { status: r.status, lines: (await r.text()).trim().split('\n').length };
  });
  const faces = (await (await fetch(`${base.origin}/api/meta?t=${tok}`)).json()).meshes[0].faces;
  check(dl.status === 200 && dl.lines === faces, `the .seg download has one label per face (${dl.lines} of ${faces})`);
  check(errors.length === 0, `no page errors ${errors.join('; ')}`);
  await page.close();
  const code = await stopView(fx.proc);
  check(code === 0, `Ctrl-C stops the server cleanly (exit ${code})`);
  const temps = readdirSync(env.CACHE_DIR).filter((f) => !f.endsWith('.art'));
  check(temps.length === 0, `no temporary files left in the cache (${temps.join(', ')})`);
  console.log(`fixture K-change latency: median ${median(fixtureLat).toFixed(1)} ms of [${fixtureLat.map((x) => x.toFixed(1)).join(', ')}]`);

  // ---- the largest benchmark mesh: latency, and the README's picture ----
  if (env.BIG_MESH) {
    const t0 = Date.now();
    const big = await startView([env.BIG_MESH]);
    procs.push(big.proc);
    console.log(`big mesh: step 1 ready after ${((Date.now() - t0) / 1000).toFixed(1)} s`);
    const p = await browser.newPage();
    await p.goto(big.url);
    await waitIdle(p);
    // the server computes the other Ks ahead after the first request; wait for it
    const st = await p.evaluate(() => ({ ...window.smcmrState }));
    const u = new URL(big.url);
    const seg = `${u.origin}/api/segment?` + new URLSearchParams({
      t: u.searchParams.get('t'), mesh: 0, feature: st.feature, method: st.method,
      cleanup: st.cleanup, k: st.k,
    });
    const t1 = Date.now();
    for (;;) {
      const b = await (await fetch(seg)).arrayBuffer();
      const L = new DataView(b).getUint32(0, true);
      const j = JSON.parse(new TextDecoder().decode(new Uint8Array(b, 4, L)));
      if (j.ks_in_memory >= 11 || Date.now() - t1 > 300_000) break;
      await new Promise((r) => setTimeout(r, 250));
    }
    console.log(`big mesh: every K in memory after ${((Date.now() - t1) / 1000).toFixed(1)} s more`);
    const lats = [];
    for (const k of [5, 6, 7, 8, 9, 10, 11, 12, 4, 3]) {
      const s = await setK(p, k);
      lats.push(s.lastLatencyMs);
      console.log(`big K = ${k}: ${s.parts} parts, ${s.lastLatencyMs.toFixed(1)} ms (server ${s.serverMs.toFixed(1)} ms)`);
    }
    const med = median(lats);
    console.log(`K-change latency on ${env.BIG_MESH}: median ${med.toFixed(1)} ms, max ${Math.max(...lats).toFixed(1)} ms`);
    check(med < BUDGET, `median K change under ${BUDGET} ms (${med.toFixed(1)} ms)`);
    await setK(p, 6);
    if (env.SCREENSHOT) writeFileSync(env.SCREENSHOT, await p.screenshot());
    await p.close();
    check((await stopView(big.proc)) === 0, 'Ctrl-C stops the big-mesh server');
  } else {
    console.log('skip: latency on the largest benchmark mesh (no benchmark: set SMCMR_PSB or ../shared)');
  }
} catch (e) {
  failed++;
  console.log(`FAIL: ${e.stack || e}`);
} finally {
  for (const p of procs) if (p.exitCode === null) p.kill('SIGKILL');
  await browser.close();
  rmSync(userData, { recursive: true, force: true });
}
console.log(`browser: ${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
