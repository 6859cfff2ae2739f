// Assembles the web viewer's site (web/CMakeLists.txt runs it): the page's modules bundled with
// the parts of three.js they use into minified files (esbuild, from npm), the decoder and the
// style sheet, every file but index.html named by a hash of its content (so a server may let
// browsers keep them for good: scripts/nginx_serve.sh does), a gzip copy of each next to it
// (for nginx's gzip_static) and manifest.json (the files and their sizes, for the figures).
// Usage: node web/build_site.mjs --page web/page --npm NPM_DIR --decoder DIR --out SITE_DIR
//   NPM_DIR  where web/fetch_npm.sh installed three and esbuild
//   DIR      where emscripten wrote mocast_decoder.js and mocast_decoder.wasm
//   SITE_DIR where the site goes (the previous build's files, by its manifest, are replaced)
import { createRequire } from 'node:module';
import crypto from 'node:crypto';
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';

const argv = process.argv.slice(2);
const opt = (name) => {
  const i = argv.indexOf(`--${name}`);
  if (i < 0 || i + 1 >= argv.length) {
    console.error('usage: node web/build_site.mjs --page DIR --npm DIR --decoder DIR --out DIR');
    process.exit(1);
  }
  return path.resolve(argv[i + 1]);
};
const [pageDir, npmDir, decoderDir, out] = ['page', 'npm', 'decoder', 'out'].map(opt);
const fail = (why) => { console.error(`build_site: ${why}`); process.exit(2); };
for (const f of [path.join(pageDir, 'index.html'), path.join(decoderDir, 'mocast_decoder.js'),
                 path.join(decoderDir, 'mocast_decoder.wasm')]) {
  if (!fs.existsSync(f)) fail(`${f} is missing`);
}
let esbuild;
try {
  esbuild = createRequire(path.join(npmDir, 'package.json'))('esbuild');
} catch (e) {
  fail(`esbuild not found in ${npmDir} (web/fetch_npm.sh installs it): ${e.message}`);
}

// The previous build's files go (those its manifest lists); anything else in the folder, such
// as a .mocast file put there to be served, stays.
const oldManifest = path.join(out, 'manifest.json');
if (fs.existsSync(oldManifest)) {
  for (const f of JSON.parse(fs.readFileSync(oldManifest, 'utf8')).files) {
    for (const name of [f.name, `${f.name}.gz`]) fs.rmSync(path.join(out, path.basename(name)), { force: true });
  }
  fs.rmSync(oldManifest);
}
fs.mkdirSync(out, { recursive: true });
const hashOf = (bytes) => crypto.createHash('sha256').update(bytes).digest('hex').slice(0, 8).toUpperCase();
const hashedName = (name, bytes) => name.replace(/(\.[a-z]+)$/, `-${hashOf(bytes)}$1`);

// The decoder: the glue names its .wasm, which gets a hashed name too.
const wasm = fs.readFileSync(path.join(decoderDir, 'mocast_decoder.wasm'));
const wasmName = hashedName('mocast_decoder.wasm', wasm);
fs.writeFileSync(path.join(out, wasmName), wasm);
const glueText = fs.readFileSync(path.join(decoderDir, 'mocast_decoder.js'), 'utf8');
if (glueText.split('"mocast_decoder.wasm"').length !== 2) fail('mocast_decoder.js does not name "mocast_decoder.wasm" exactly once');
const glue = Buffer.from(glueText.replace('"mocast_decoder.wasm"', `"${wasmName}"`));
const glueName = hashedName('mocast_decoder.js', glue);
fs.writeFileSync(path.join(out, glueName), glue);
const css = fs.readFileSync(path.join(pageDir, 'viewer.css'));
const cssName = hashedName('viewer.css', css);
fs.writeFileSync(path.join(out, cssName), css);

// The page's two modules (boot.js: the stream; viewer.js: the renderer and panel), their shared
// code in a chunk, and what they import only when used (the GLB exporter and loader) in chunks
// of their own. three.js's licence comment is kept.
const result = await esbuild.build({
  entryPoints: [path.join(pageDir, 'boot.js'), path.join(pageDir, 'viewer.js')],
  bundle: true, splitting: true, format: 'esm', minify: true, target: 'es2022',
  nodePaths: [path.join(npmDir, 'node_modules')],
  outdir: out, entryNames: '[name]-[hash]', chunkNames: '[name]-[hash]',
  metafile: true, logLevel: 'warning',
});
const entries = {};
for (const [file, o] of Object.entries(result.metafile.outputs)) {
  if (o.entryPoint) entries[path.basename(o.entryPoint)] = { file: path.basename(file), imports: o.imports };
}
// What the page loads before its first frame (the rest is imported when used).
const initial = new Set(['index.html', glueName, wasmName, cssName]);
const addStatic = (file) => {
  if (initial.has(file)) return;
  initial.add(file);
  const o = Object.entries(result.metafile.outputs).find(([f]) => path.basename(f) === file);
  for (const i of o ? o[1].imports : []) if (i.kind === 'import-statement') addStatic(path.basename(i.path));
};
// (esbuild makes each dynamically imported module an entry point of its own.)
const pageModules = ['boot.js', 'viewer.js'];
for (const name of pageModules) {
  if (!entries[name]) fail(`esbuild wrote no bundle for ${name}`);
  addStatic(entries[name].file);
}

// index.html: the hashed names, and each module's static imports preloaded with it.
let html = fs.readFileSync(path.join(pageDir, 'index.html'), 'utf8');
const swap = (from, to) => {
  if (html.split(from).length !== 2) fail(`index.html does not have ${from} exactly once`);
  html = html.replace(from, to);
};
swap('src="mocast_decoder.js"', `src="${glueName}"`);
swap('href="viewer.css"', `href="${cssName}"`);
const preloaded = new Set();
for (const name of pageModules) {
  const e = entries[name];
  const preload = e.imports.filter((i) => i.kind === 'import-statement' && !preloaded.has(i.path))
    .map((i) => { preloaded.add(i.path); return `<link rel="modulepreload" href="${path.basename(i.path)}">\n`; }).join('');
  swap(`<script type="module" src="${name}"></script>`, `${preload}<script type="module" src="${e.file}"></script>`);
}
fs.writeFileSync(path.join(out, 'index.html'), html);
const written = [wasmName, glueName, cssName, 'index.html',
                 ...Object.keys(result.metafile.outputs).map((f) => path.basename(f))];

// gzip copies and the manifest.
const files = [];
for (const name of written.sort()) {
  const bytes = fs.readFileSync(path.join(out, name));
  const gz = zlib.gzipSync(bytes, { level: 9 });
  fs.writeFileSync(path.join(out, `${name}.gz`), gz);
  files.push({ name, bytes: bytes.length, gzip: gz.length, initial: initial.has(name) });
}
const manifest = { decoder: { js: glueName, wasm: wasmName }, files };
fs.writeFileSync(path.join(out, 'manifest.json'), JSON.stringify(manifest, null, 1) + '\n');
const total = (k) => files.reduce((s, f) => s + f[k], 0);
console.log(`build_site: ${files.length} files in ${out}, ${total('bytes')} bytes (${total('gzip')} gzip)`);
