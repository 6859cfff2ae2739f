// The web viewer's figures (web/bench/run_web_bench.sh runs it): the WebAssembly decoder's time
// for the whole cow stream in Chromium beside the native decoder's, the size of the .wasm and
// .js and of everything the page loads, and the time from opening the page to the first coarse
// frame drawn at 4.49 Mbit/s (the page's own pacing, the page and decoder from the browser's
// cache), with the page clock's times of its steps. A real nginx serves everything.
// Usage: node web/bench/web_bench.mjs [--build build] [--runs 5] [--sequence pcow]
import { spawn, spawnSync } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';

const argv = process.argv.slice(2);
const opt = (name, def) => { const i = argv.indexOf(`--${name}`); return i >= 0 ? argv[i + 1] : def; };
const build = path.resolve(opt('build', 'build'));
const runs = Number(opt('runs', '5'));
const sequence = opt('sequence', 'pcow');
const repo = path.resolve(path.dirname(new URL(import.meta.url).pathname), '..', '..');
const site = path.join(build, 'web', 'site');
const mocast = path.join(build, 'codec', 'cli', 'mocast');
const chromiumPath = '/usr/bin/chromium';
for (const [f, why] of [[path.join(site, 'manifest.json'), 'build the default target (needs emscripten)'],
                        [mocast, 'build the mocast target'], [chromiumPath, 'scripts/setup.sh installs chromium']]) {
  if (!fs.existsSync(f)) { console.error(`missing ${f}: ${why}`); process.exit(2); }
}
const playwright = createRequire(path.join(build, 'web', 'npm', 'package.json'))('playwright-core');

function run(args) {
  const r = spawnSync(args[0], args.slice(1), { encoding: 'utf8' });
  if (r.status !== 0) throw new Error(`${args.join(' ')}: ${r.stderr}`);
  return r.stdout;
}
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };

// The sequence, unpacked into the build tree and encoded with the default options.
const benchDir = path.join(build, 'web', 'bench');
fs.mkdirSync(benchDir, { recursive: true });
const objDir = path.join(build, 'test-data', sequence);
if (!fs.existsSync(objDir)) {
  fs.mkdirSync(path.join(build, 'test-data'), { recursive: true });
  run(['tar', '-xJf', path.join(repo, '..', 'shared', 'data', 'obj-sequences', `${sequence}.tar.xz`), '-C', path.join(build, 'test-data')]);
}
const stream = path.join(benchDir, `${sequence}.mocast`);
// Encoded again when the mocast binary is newer: an older encoder's stream may be one this
// build refuses, or (a format changed without a version bump) one it cannot decode.
const stale = () => !fs.existsSync(stream) || fs.statSync(stream).mtimeMs < fs.statSync(mocast).mtimeMs;
if (stale()) run([mocast, 'encode', objDir, '-o', stream, '--force']);
const streamBytes = fs.statSync(stream).size;

// Native: `mocast decode` (decode_file: all chunks, bases, reconstruction), best of the runs.
let native = Infinity;
for (let r = 0; r < runs; ++r) {
  const j = JSON.parse(run([mocast, 'decode', stream, '-o', path.join(benchDir, 'native.pc2'), '--force', '--json']));
  native = Math.min(native, j.seconds * 1000);
}

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'mocast-web-bench-'));
fs.chmodSync(tmp, 0o755);
const root = path.join(tmp, 'root');
fs.cpSync(site, root, { recursive: true });
fs.copyFileSync(stream, path.join(root, `${sequence}.mocast`));
const port = await new Promise((resolve) => {
  const s = net.createServer().listen(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => resolve(p)); });
});
const nginx = spawn('/bin/sh', [path.join(repo, 'scripts', 'nginx_serve.sh'), root, path.join(tmp, 'work'), String(port)],
                    { stdio: 'inherit' });
const up = () => new Promise((r) => { const c = net.connect(port, '127.0.0.1', () => { c.end(); r(true); }); c.on('error', () => r(false)); });
for (let i = 0; i < 200 && !(await up()); ++i) await new Promise((r) => setTimeout(r, 50));

const browser = await playwright.chromium.launchPersistentContext(path.join(tmp, 'profile'), {
  executablePath: chromiumPath, headless: true, viewport: { width: 640, height: 480 },
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const page = browser.pages()[0] || await browser.newPage();
const base = `http://127.0.0.1:${port}/index.html?src=${sequence}.mocast`;
try {
  await page.goto(`${base}&target=1000`);
  await page.waitForFunction(() => window.mocastViewer && window.mocastViewer.state.phase === 'stopped', null, { timeout: 60000 });
  const wasm = await page.evaluate(async ([url, n]) => window.mocastViewer.benchDecode(url, n), [`${sequence}.mocast`, runs]);

  // Page open -> first coarse frame at 4.49 Mbit/s; the first visit above filled the cache.
  const first = [], complete = [], steps = [];
  for (let r = 0; r < runs; ++r) {
    // Waited for by the page's console messages: polling it (waitForFunction) would put
    // playwright's injected script (tens of ms) onto the page's thread while it loads.
    const ended = new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error('the page did not complete in 120 s')), 120000);
      const on = (m) => {
        const t = m.text();
        if (t !== 'mocast: complete' && !(m.type() === 'error' && t.startsWith('mocast: '))) return;
        clearTimeout(timer);
        page.off('console', on);
        resolve();
      };
      page.on('console', on);
    });
    await page.goto(`${base}&cap=4.49`);
    await ended;
    const s = await page.evaluate(() => window.mocastViewer.state);
    if (s.phase !== 'complete') throw new Error(`page error: ${s.error}`);
    first.push(s.firstFrameMs);
    steps.push(s);
    complete.push(s.completeMs);
  }
  const manifest = JSON.parse(fs.readFileSync(path.join(site, 'manifest.json'), 'utf8'));
  const file = (name) => manifest.files.find((f) => f.name === name);
  const js = file(manifest.decoder.js), wasmFile = file(manifest.decoder.wasm);
  const initial = manifest.files.filter((f) => f.initial);
  const sum = (fs, k) => fs.reduce((a, f) => a + f[k], 0);
  const load = os.loadavg().map((x) => x.toFixed(1)).join(' / ');
  console.log(`web viewer figures (${sequence}, ${streamBytes} bytes, ${runs} runs; load average ${load} on ${os.cpus().length} cores)`);
  console.log(`decode of the whole stream: wasm in chromium ${wasm.toFixed(1)} ms (best, single thread), native ${native.toFixed(1)} ms (best, mocast decode, ${os.cpus().length} threads): ${(wasm / native).toFixed(2)}x`);
  console.log(`decoder size: mocast_decoder.wasm ${wasmFile.bytes} B + mocast_decoder.js ${js.bytes} B = ${wasmFile.bytes + js.bytes} B (gzip -9: ${wasmFile.gzip + js.gzip} B)`);
  console.log(`page size: ${initial.length} files loaded before the first frame, ${sum(initial, 'bytes')} B (gzip -9: ${sum(initial, 'gzip')} B): ${initial.map((f) => f.name).join(' ')}`);
  const aa = steps[0].antialias;
  console.log(`renderer: ${aa === undefined ? 'not reported by this page' : aa ? 'multisampling' : 'no multisampling (a software rasteriser)'}`);
  console.log(`page open -> first coarse frame at 4.49 Mbit/s: median ${median(first).toFixed(0)} ms (min ${Math.min(...first).toFixed(0)}, max ${Math.max(...first).toFixed(0)}); -> complete: median ${median(complete).toFixed(0)} ms`);
  // The steps overlap (the base packet is fetched while the decoder and three.js load), so
  // they are given as times on the page clock, not as parts of a sum.
  const m = (k) => (steps.every((s) => typeof s[k] === 'number') ? median(steps.map((s) => s[k])).toFixed(0) : '-');
  console.log(`  page clock (medians, ms since opening): base packet requested ${m('baseRequestMs')}, decoder loaded ${m('moduleMs')}, ` +
              `base packet in ${m('baseInMs')}, three.js and viewer loaded ${m('viewerMs')}, base decoded ${m('openMs')}, ` +
              `first frame reconstructed ${m('frameReconstructedMs')} (in ${m('frameReconstructionMs')} ms, the GFT bases included), first frame drawn ${m('firstFrameMs')} (by the GPU ${m('firstFrameGpuMs')}), ` +
              `whole base animation reconstructed and drawn ${m('allFramesMs')}`);
} finally {
  await browser.close();
  nginx.kill('SIGTERM');
  fs.rmSync(tmp, { recursive: true, force: true });
}
