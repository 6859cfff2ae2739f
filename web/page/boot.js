// Opens the stream of ?src= as soon as the decoder is in, without waiting for three.js, which
// only the renderer (viewer.js) needs: the index is read and the base packet decoded while
// three.js is still loading. viewer.js takes the opened stream over (window.mocastBoot) for
// its first run, and reconstructs it once its renderer has sent the shaders off to compile
// (the GPU process compiles them meanwhile); later runs (new k1/k2) it starts itself.
import { loadModule, RangeStream, sessionOptions } from './stream.js';

async function boot() {
  const mod = await loadModule();
  const moduleMs = performance.now();
  const params = new URLSearchParams(location.search);
  const src = params.get('src');
  if (!src) return { mod, moduleMs, stream: null, opened: null };
  const stream = new RangeStream(mod, new URL(src, location.href).href,
                                 sessionOptions((name) => params.get(name)), globalThis.mocastPrefetch);
  const opened = stream.openBase();
  opened.catch(() => {});  // viewer.js awaits it and shows the error
  return { mod, moduleMs, stream, opened };
}

window.mocastBoot = boot();
window.mocastBoot.catch(() => {});
