// ctest web_browser_viewer: the web viewer in a real browser. A real nginx
// (scripts/nginx_serve.sh) serves the site (<build>/web/site) and a sample encode; Debian's
// chromium, headless, driven by playwright-core, opens the page and must
//  - draw the shown frame first, reconstructed alone, the same as the whole reconstruction's,
//  - show the base packet ("base shown": here the quality target stops the run after it),
//    then refine in place to "complete" after "continue",
//  - compute for every prefix the same true KG as the native decoder (`mocast decode --chunks c`
//    then `mocast eval`),
//  - render non-blank pictures, the complete one closer to a native full-quality render
//    (the native decode's positions shown in the same page and camera) than the base one,
//  - export a GLB that three.js's GLTFLoader loads with every frame's positions (and load the
//    CLI's `mocast decode -o x.glb` likewise),
//  - show an error message for a missing file (404), a file that is not a mocast stream, a
//    truncated file and a corrupt chunk.
// Exit 0 passed, 1 failed, 77 skipped (chromium, the site or playwright-core missing: printed).
import { spawn, spawnSync, execFileSync } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';

const args = Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) => {
  if (a.startsWith('--')) acc.push([a.slice(2), all[i + 1]]);
  return acc;
}, []));
const build = path.resolve(args.build || 'build');
const scripts = path.resolve(args.scripts || 'scripts');
const chromiumPath = process.env.MOCAST_CHROMIUM || '/usr/bin/chromium';
const site = path.join(build, 'web', 'site');
const mocast = path.join(build, 'codec', 'cli', 'mocast');
const deadline = Date.now() + 200_000;

function skip(why) {
  console.log(`SKIPPED: ${why}`);
  process.exit(77);
}
if (!fs.existsSync(chromiumPath)) skip(`${chromiumPath} not found (scripts/setup.sh installs chromium)`);
if (!fs.existsSync(path.join(site, 'manifest.json'))) skip(`${site} not built (the mocast_web_site target)`);
if (!fs.existsSync(mocast)) skip(`${mocast} not built`);
let playwright;
try {
  playwright = createRequire(path.join(build, 'web', 'npm', 'package.json'))('playwright-core');
} catch (e) {
  skip(`playwright-core not found in ${build}/web/npm (web/fetch_npm.sh fetches it): ${e.message}`);
}

let passed = 0, failed = 0;
function check(ok, what, detail = '') {
  if (ok) ++passed; else ++failed;
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? ': ' + detail : ''}`);
  return ok;
}
function run(argv) {
  const r = spawnSync(argv[0], argv.slice(1), { encoding: 'utf8' });
  if (r.status !== 0) throw new Error(`${argv.join(' ')} exited ${r.status}: ${r.stderr}`);
  return r.stdout;
}
const freePort = () => new Promise((resolve) => {
  const s = net.createServer().listen(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => resolve(p)); });
});
const portOpen = (port) => new Promise((resolve) => {
  const c = net.connect(port, '127.0.0.1', () => { c.end(); resolve(true); });
  c.on('error', () => resolve(false));
});

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'mocast-web-test-'));
fs.chmodSync(tmp, 0o755);
const root = path.join(tmp, 'root');
const out = path.join(build, 'web', 'test-out');
fs.mkdirSync(out, { recursive: true });
fs.cpSync(site, root, { recursive: true });

// The stream and its native references.
run([mocast, "encode", "sample:", "-o", path.join(root, "sample.mocast"), "--chunk", "25"]);
run([mocast, 'convert', 'sample:', path.join(root, 'original.pc2')]);
const info = JSON.parse(run([mocast, 'info', path.join(root, 'sample.mocast'), '--json']));
const payloads = info.rd_table.length;
const nativeKg = [];
for (let c = 0; c < payloads; ++c) {
  const pc2 = path.join(tmp, `prefix${c}.pc2`);
  run([mocast, 'decode', path.join(root, 'sample.mocast'), '--chunks', String(c), '-o', pc2]);
  nativeKg.push(JSON.parse(run([mocast, 'eval', 'sample:', pc2, '--json'])).kg_error_percent);
  if (c === payloads - 1) fs.copyFileSync(pc2, path.join(root, 'native_full.pc2'));
}
run([mocast, 'decode', path.join(root, 'sample.mocast'), '-o', path.join(root, 'native_full.glb')]);
// Error cases: not a mocast file, and a byte flipped inside the last refinement chunk.
fs.writeFileSync(path.join(root, 'notmocast.mocast'), 'this is plain text, not a stream\n'.repeat(200));
const bytes = fs.readFileSync(path.join(root, 'sample.mocast'));
const chunks = info.sections.filter((s) => s.type === 'CHNK');
const lastChunk = chunks[chunks.length - 1];
bytes[lastChunk.offset + Math.floor(lastChunk.length / 2)] ^= 0x5a;
fs.writeFileSync(path.join(root, 'corrupt.mocast'), bytes);
fs.writeFileSync(path.join(root, 'truncated.mocast'), fs.readFileSync(path.join(root, 'sample.mocast')).subarray(0, lastChunk.offset + 10));

const port = await freePort();
const nginx = spawn('/bin/sh', [path.join(scripts, 'nginx_serve.sh'), root, path.join(tmp, 'work'), String(port)],
                    { stdio: ['ignore', 'inherit', 'inherit'] });
let browser = null;
const cleanup = async () => {
  if (browser) await browser.close().catch(() => {});
  nginx.kill('SIGTERM');
  fs.rmSync(tmp, { recursive: true, force: true });
};
process.on('SIGTERM', async () => { await cleanup(); process.exit(1); });

try {
  for (let i = 0; i < 200 && !(await portOpen(port)); ++i) await new Promise((r) => setTimeout(r, 50));
  if (!(await portOpen(port))) throw new Error('nginx did not start');
  const base = `http://127.0.0.1:${port}/`;

  browser = await playwright.chromium.launchPersistentContext(path.join(tmp, 'profile'), {
    executablePath: chromiumPath,
    headless: true,
    viewport: { width: 640, height: 480 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const page = browser.pages()[0] || await browser.newPage();
  const consoleLines = [];
  page.on('console', (m) => consoleLines.push(`${m.type()}: ${m.text()}`));
  page.on('pageerror', (e) => consoleLines.push(`pageerror: ${e.message}`));
  const waitPhase = async (phases, ms = 60_000) => {
    await page.waitForFunction((p) => window.mocastViewer && p.includes(window.mocastViewer.state.phase),
                               phases, { timeout: Math.min(ms, deadline - Date.now()) });
    return page.evaluate(() => window.mocastViewer.state.phase);
  };

  // The stream: the quality target 1000 % stops the run after the base packet.
  const frame = 40;
  await page.goto(`${base}index.html?src=sample.mocast&ref=original.pc2&target=1000&frame=${frame}`);
  let phase = await waitPhase(['stopped', 'error']);
  check(phase === 'stopped', 'base shown, then the quality target stops the run', phase);
  const afterBase = await page.evaluate(() => window.mocastViewer.state.log.length);
  check(afterBase === 1, 'only the base packet was decoded', `${afterBase} payloads`);
  // The first picture: the shown frame reconstructed alone and drawn before the rest of the
  // animation, with the values the whole reconstruction then gives that frame, bit for bit.
  const first = await page.evaluate(() => {
    const v = window.mocastViewer, s = v.state, one = v.firstFramePositions(), all = v.positions();
    const n3 = one ? one.length : 0, at = (s.firstFrame ?? 0) * n3;
    let differing = 0;
    for (let i = 0; i < n3; ++i) if (Object.is(one[i], all[at + i]) === false) ++differing;
    return { frame: s.firstFrame, firstMs: s.firstFrameMs, allMs: s.allFramesMs, n3, total: all.length, differing };
  });
  const defaultAa = await page.evaluate(() => window.mocastViewer.state.antialias);
  check(defaultAa === false, 'SwiftShader: no multisampling by default', `antialias ${defaultAa}`);
  check(first.frame === frame && first.firstMs < first.allMs,
        'the first frame is drawn before the rest of the base animation is reconstructed',
        `frame ${first.frame} drawn at ${first.firstMs?.toFixed(0)} ms, all frames at ${first.allMs?.toFixed(0)} ms`);
  check(first.n3 > 0 && first.total > first.n3 && first.differing === 0,
        'the first frame equals that frame of the whole reconstruction bit for bit',
        `${first.differing} of ${first.n3} values differ`);
  const baseCapture = await page.evaluate(() => window.mocastViewer.capture('base'));
  await page.screenshot({ path: path.join(out, 'base.png') });
  check(baseCapture.nonBackground > 0.005, 'the base picture is not blank', `${(baseCapture.nonBackground * 100).toFixed(1)} % of the pixels`);

  // Continue without a target: refined in place to the end.
  await page.fill('#c-target', '0');
  await page.dispatchEvent('#c-target', 'change');
  await page.click('#c-continue');
  phase = await waitPhase(['complete', 'error']);
  check(phase === 'complete', 'refined to complete after continue', phase);
  const log = await page.evaluate(() => window.mocastViewer.state.log);
  check(log.length === payloads, 'every payload decoded', `${log.length} of ${payloads}`);
  for (const e of log) {
    check(e.kgTrue !== null && Math.abs(e.kgTrue - nativeKg[e.chunk]) <= 1e-4 * Math.max(1, nativeKg[e.chunk]),
          `payload ${e.chunk}: the page's KG equals the native decoder's`,
          `${e.kgTrue?.toFixed(6)} vs ${nativeKg[e.chunk].toFixed(6)} % (reported ${e.kgReported.toFixed(4)})`);
  }
  const fullCapture = await page.evaluate(() => window.mocastViewer.capture('full'));
  await page.screenshot({ path: path.join(out, 'full.png') });
  check(fullCapture.nonBackground > 0.005, 'the complete picture is not blank');
  const shownFrame = await page.evaluate(() => document.getElementById('s-frame').textContent);
  check(shownFrame.startsWith(`${frame + 1} /`), 'playback stayed on the paused frame through refinement', shownFrame);

  // The native full decode's positions in the same page and camera.
  const diffs = await page.evaluate(async () => {
    const b = await (await fetch('native_full.pc2')).arrayBuffer();
    const v = window.mocastViewer;
    const mine = v.positions();
    v.showPositions(new Float32Array(b.slice(32)));
    v.capture('native');
    v.showPositions(mine);
    return { full: v.difference('full', 'native'), base: v.difference('base', 'native') };
  });
  check(diffs.full < diffs.base, 'the complete picture is closer to the native render than the base one',
        `mean |diff| full ${diffs.full.toFixed(3)}, base ${diffs.base.toFixed(3)}`);

  // GLB: the page's export and the CLI's, through three.js's GLTFLoader, against the positions.
  const glb = await page.evaluate(async () => {
    const v = window.mocastViewer;
    const load = async (buffer, frames) => {
      const gltf = await v.parseGlb(buffer);
      let mesh = null;
      gltf.scene.traverse((o) => { if (o.isMesh && !mesh) mesh = o; });
      const targets = mesh.geometry.morphAttributes.position || [];
      const base = mesh.geometry.attributes.position.array;
      const track = gltf.animations[0]?.tracks[0];
      let maxErr = 0, scale = 0;
      for (let k = 0; k < targets.length; ++k) {
        const t = targets[k].array, want = frames.subarray(k * base.length, (k + 1) * base.length);
        for (let i = 0; i < base.length; ++i) {
          const p = mesh.geometry.morphTargetsRelative ? base[i] + t[i] : t[i];
          maxErr = Math.max(maxErr, Math.abs(p - want[i]));
          scale = Math.max(scale, Math.abs(want[i]));
        }
      }
      return { targets: targets.length, keys: track ? track.times.length : 0, duration: gltf.animations[0]?.duration,
               maxErr, scale };
    };
    const page = await load(await v.exportGlb(), v.positions());
    const b = await (await fetch('native_full.pc2')).arrayBuffer();
    const cli = await load(await (await fetch('native_full.glb')).arrayBuffer(), new Float32Array(b.slice(32)));
    return { page, cli, frames: v.frames };
  });
  for (const [name, r] of [['the page', glb.page], ['mocast decode -o', glb.cli]]) {
    check(r.targets === glb.frames && r.keys === glb.frames, `GLB from ${name}: one morph target and one key per frame`,
          `${r.targets} targets, ${r.keys} keys, ${glb.frames} frames`);
    check(r.maxErr <= 4 * r.scale * 2 ** -23, `GLB from ${name}: GLTFLoader's positions are the decode's within float rounding`,
          `max error ${r.maxErr.toExponential(2)}`);
  }

  // Frame skipping over ranges (chunk headers, then only the lanes received), at a 1 Mbit/s
  // cap paced by the page: the KG of every prefix equals the native decode with the same k1/k2,
  // and the bytes took at least the time the cap allows.
  // Set in the panel after the base is shown: each change restarts from the base packet.
  await page.goto(`${base}index.html?src=sample.mocast&ref=original.pc2&cap=1`);
  await page.waitForFunction(() => window.mocastViewer && window.mocastViewer.state.log.length > 0, null, { timeout: 60_000 });
  for (const [id, value] of [['#c-k1', '2'], ['#c-k2', '4']]) {
    await page.fill(id, value);
    await page.dispatchEvent(id, 'change');
  }
  await page.waitForFunction(() => {
    const s = window.mocastViewer.state;
    return s.phase === 'error' || (s.phase === 'complete' && s.log.length > 0 && s.log[0].k1 === 2 && s.log[0].k2 === 4);
  }, null, { timeout: 60_000 });
  phase = await page.evaluate(() => window.mocastViewer.state.phase);
  check(phase === 'complete', 'k1/k2 2/4 set in the panel at 1 Mbit/s: restarted and complete', phase);
  const skipped = await page.evaluate(() => window.mocastViewer.state);
  for (const e of skipped.log) {
    const pc2 = path.join(tmp, `skip${e.chunk}.pc2`);
    run([mocast, 'decode', path.join(root, 'sample.mocast'), '--chunks', String(e.chunk), '--k1', '2', '--k2', '4', '-o', pc2]);
    const kg = JSON.parse(run([mocast, 'eval', 'sample:', pc2, '--json'])).kg_error_percent;
    check(Math.abs(e.kgTrue - kg) <= 1e-4 * Math.max(1, kg), `k1/k2 payload ${e.chunk}: the page's KG equals the native decoder's`,
          `${e.kgTrue.toFixed(6)} vs ${kg.toFixed(6)} %`);
  }
  const last = skipped.log[skipped.log.length - 1];
  const minSeconds = 0.9 * last.wireBytes * 8 / 1e6;
  const seconds = (skipped.completeMs - skipped.startMs) / 1000;
  check(seconds >= minSeconds, 'the 1 Mbit/s cap paces the transfer',
        `${last.wireBytes} bytes on the wire in ${seconds.toFixed(2)} s (at least ${minSeconds.toFixed(2)} s)`);
  check(last.bytes < info.bytes, 'k1/k2 receives fewer bytes than the file', `${last.bytes} of ${info.bytes} bytes`);

  // Multisampling: off by default on SwiftShader (this browser), on with &aa=on, which takes
  // the path a GPU takes (a fresh canvas with a multisampled context) and still draws.
  await page.goto(`${base}index.html?src=sample.mocast&target=1000&aa=on`);
  phase = await waitPhase(['stopped', 'error']);
  const aa = await page.evaluate(() => ({ on: window.mocastViewer.state.antialias, canvases: document.querySelectorAll('canvas').length,
                                          picture: window.mocastViewer.capture('aa') }));
  check(phase === 'stopped' && aa.on === true && aa.canvases === 1 && aa.picture.nonBackground > 0.005,
        '&aa=on: multisampled on a fresh canvas, and drawn',
        `${phase}, antialias ${aa.on}, ${aa.canvases} canvas, ${(aa.picture.nonBackground * 100).toFixed(1)} % of the pixels`);

  // The stream does not wait for the decoder: with the .wasm held back 1.5 s, the base
  // packet's range was requested (by index.html's first script) and in before it had loaded.
  await page.route('**/*.wasm', async (route) => { await new Promise((r) => setTimeout(r, 1500)); await route.continue(); });
  await page.goto(`${base}index.html?src=sample.mocast&target=1000`);
  phase = await waitPhase(['stopped', 'error']);
  const early = await page.evaluate(() => window.mocastViewer.state);
  check(phase === 'stopped' && early.baseResponseMs < early.moduleMs && early.moduleMs > 1500,
        'the base packet is fetched while the decoder loads',
        `requested at ${early.baseRequestMs?.toFixed(0)} ms, arriving at ${early.baseResponseMs?.toFixed(0)} ms, decoder loaded at ${early.moduleMs?.toFixed(0)} ms`);
  await page.unroute('**/*.wasm');

  // nginx sends the site's hashed files for keeps and gzipped, index.html for revalidation.
  const manifest = JSON.parse(fs.readFileSync(path.join(site, 'manifest.json'), 'utf8'));
  for (const name of [manifest.decoder.wasm, manifest.decoder.js, 'index.html']) {
    const r = await fetch(`${base}${name}`, { headers: { 'Accept-Encoding': 'gzip' } });
    const cache = r.headers.get('cache-control') || '', enc = r.headers.get('content-encoding') || '';
    await r.arrayBuffer();
    check(r.ok && enc === 'gzip' && (name === 'index.html' ? cache === 'no-cache' : /immutable/.test(cache)),
          `${name}: served gzipped, Cache-Control as named`, `${r.status}, ${enc || 'no encoding'}, ${cache || 'no Cache-Control'}`);
  }

  // Errors are shown on the page.
  for (const [src, expect] of [['missing.mocast', /404/], ['notmocast.mocast', /not a mocast stream/],
                                 ['truncated.mocast', /truncated/],
                                 ['corrupt.mocast', /chunk|CRC|corrupt/i]]) {
    await page.goto(`${base}index.html?src=${src}`);
    phase = await waitPhase(['error', 'complete']);
    const message = await page.evaluate(() => document.getElementById('error').hidden ? '' : document.getElementById('error').textContent);
    check(phase === 'error' && expect.test(message), `${src}: the page shows the error`, message);
    if (src === 'corrupt.mocast') {
      const c = await page.evaluate(() => window.mocastViewer.capture('corrupt'));
      check(c.nonBackground > 0.005, 'corrupt chunk: the picture of the chunks before it stays');
      await page.screenshot({ path: path.join(out, 'corrupt.png') });
    }
  }
  const pageErrors = consoleLines.filter((l) => l.startsWith('pageerror'));
  check(pageErrors.length === 0, 'no uncaught page errors', pageErrors.join('; '));
  if (failed) console.log(consoleLines.join('\n'));
} catch (e) {
  check(false, 'browser test ran to the end', e.stack || String(e));
} finally {
  await cleanup();
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
