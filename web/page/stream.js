// The page's side of the WebAssembly decoder (mocast_decoder.js, web/wasm/mocast_wasm.cpp) and
// the HTTP range transport. Reads a .mocast file as client/http_stream.cpp does: header and
// index in one range request, the rest of the base packet in one, each chunk in one (with
// k1/k2: the chunk's header, then only the lanes the session receives). What to fetch next
// and when to stop (quality target, byte budget, stop / continue) is decided by the stream
// policy compiled into the module (codec/stream_policy.h), and so is the bandwidth cap's token
// bucket, paced on the page's clock as the native client paces its socket reads.

const kIndexProbeBytes = 4096;

export class StreamError extends Error {}

// Copies `bytes` into the module's heap for the duration of fn(ptr, size).
function withHeap(mod, bytes, fn) {
  const ptr = mod._malloc(Math.max(1, bytes.length));
  try {
    mod.HEAPU8.set(bytes, ptr);
    return fn(ptr, bytes.length);
  } finally {
    mod._free(ptr);
  }
}

const sleep = (s) => new Promise((r) => setTimeout(r, s * 1000));
const now = () => performance.now() / 1000;

// One decoder session of the module.
export class Decoder {
  constructor(mod) {
    this.mod = mod;
    this.s = mod._mc_new();
  }
  free() { this.mod._mc_free(this.s); this.s = 0; }
  error() { return this.mod.UTF8ToString(this.mod._mc_error(this.s)); }
  check(code, what) {
    if (code !== 0) throw new StreamError(`${what}: ${this.error()}`);
  }
  headerSize(bytes) {
    return withHeap(this.mod, bytes, (p, n) => this.mod._mc_header_size(this.s, p, n));
  }
  readIndex(bytes) {
    this.check(withHeap(this.mod, bytes, (p, n) => this.mod._mc_read_index(this.s, p, n)), 'index');
  }
  open(bytes, k1, k2) {
    this.check(withHeap(this.mod, bytes, (p, n) => this.mod._mc_open(this.s, p, n, k1, k2)), 'base packet');
  }
  addChunk(bytes) {
    this.check(withHeap(this.mod, bytes, (p, n) => this.mod._mc_add_chunk(this.s, p, n)), 'the stream is damaged');
  }
  chunkRanges(c, head) {
    const n = withHeap(this.mod, head, (p, size) => this.mod._mc_chunk_ranges(this.s, c, p, size));
    if (n < 0) throw new StreamError(this.error());
    const out = [];
    for (let i = 0; i < n; ++i) out.push([this.mod._mc_range_begin(this.s, i), this.mod._mc_range_end(this.s, i)]);
    return out;
  }
  // The reconstruction: a copy of the positions (the heap may move), triangles, counts.
  reconstruct() {
    const m = this.mod, s = this.s;
    m._mc_reconstruct(s);
    const n = m._mc_num_vertices(s), f = m._mc_num_frames(s);
    const positions = new Float32Array(m.HEAPF32.buffer, m._mc_positions(s), n * f * 3).slice();
    return { numVertices: n, numFrames: f, frameRate: m._mc_frame_rate(s), positions };
  }
  // Frame f alone (the values reconstruct() gives for it), before the whole animation is
  // synthesised.
  reconstructFrame(f) {
    const m = this.mod, s = this.s;
    this.check(m._mc_reconstruct_frame(s, f), 'frame');
    const n = m._mc_num_vertices(s);
    const positions = new Float32Array(m.HEAPF32.buffer, m._mc_frame_positions(s), n * 3).slice();
    return { numVertices: n, numFrames: m._mc_num_frames(s), frameRate: m._mc_frame_rate(s), frame: f, positions };
  }
  // The box of the whole animation the stream declares: [min x, y, z, max x, y, z].
  box() { return [0, 1, 2, 3, 4, 5].map((i) => this.mod._mc_box(this.s, i)); }
  triangles() {
    const m = this.mod;
    return new Uint32Array(m.HEAPU32.buffer, m._mc_triangles(this.s), m._mc_num_triangles(this.s) * 3).slice();
  }
  colors(mode) {
    const m = this.mod;
    const n = m._mc_num_vertices(this.s), k = m._mc_num_clusters(this.s);
    const p = m._mc_colors(this.s, mode === 'class' ? 1 : 0);
    return { clusters: k, rgb: new Float32Array(m.HEAPF32.buffer, p, k * n * 3).slice() };
  }
  clusterOfFrame(f) { return this.mod._mc_cluster_of_frame(this.s, f); }
  kgReported(c) { return this.mod._mc_kg_reported(this.s, c); }
  kgAgainst(original) {
    return withHeap(this.mod, new Uint8Array(original.buffer, original.byteOffset, original.byteLength),
                    (p) => this.mod._mc_kg_against(this.s, p, original.length));
  }
  get numVertices() { return this.mod._mc_num_vertices(this.s); }
  get numFrames() { return this.mod._mc_num_frames(this.s); }
  get frameRate() { return this.mod._mc_frame_rate(this.s); }
  get chunkCount() { return this.mod._mc_chunk_count(this.s); }
  get chunksReceived() { return this.mod._mc_chunks_received(this.s); }
  chunkOffset(c) { return this.mod._mc_chunk_offset(this.s, c); }
  chunkLength(c) { return this.mod._mc_chunk_length(this.s, c); }
  get baseEnd() { return this.mod._mc_base_end(this.s); }
  get fileBytes() { return this.mod._mc_file_bytes(this.s); }
}

// The session's settings from the panel's fields or the page's URL: get(name) gives the text
// of k1, k2, target (KG %) and cap (Mbit/s), or null.
export function sessionOptions(get) {
  const num = (name) => Number(get(name)) || 0;
  return {
    k1: Math.max(1, num('k1') || 1),
    k2: Math.max(1, num('k2') || 1),
    targetKg: Math.max(0, num('target')),
    capBitsPerS: Math.max(0, num('cap')) * 1e6,
  };
}

// Fetches and decodes one stream; calls onPayload(c) after payload c (0 = base) is decoded.
// `prefetch` (index.html's window.mocastPrefetch): the range requests the page started before
// the decoder had loaded, taken over when they are the ranges this stream asks for.
export class RangeStream {
  constructor(mod, url, { k1 = 1, k2 = 1, targetKg = 0, budget = 0, capBitsPerS = 0 } = {}, prefetch = null) {
    this.mod = mod;
    this.url = url;
    this.k1 = k1;
    this.k2 = k2;
    this.dec = new Decoder(mod);
    this.bytes = 0;          // payload bytes received
    this.wireBytes = 0;      // body bytes received (probes included)
    this.busySeconds = 0;    // time spent receiving bodies, and their bytes: the measured bandwidth
    this.busyBytes = 0;
    this.requests = 0;
    this.validator = null;   // ETag (or Last-Modified) and size of the file: it must not change
    this.cancelled = false;
    this.limits = { targetKg, budget };
    this.capBitsPerS = capBitsPerS;
    this.wake = null;
    this.prefetch = prefetch && prefetch.url === url ? prefetch : null;
    this.linkFreeAt = 0;     // with a cap: when the prefetched ranges were through the link (s)
    this.baseRequestMs = null;  // page clock when the base packet's range was requested
    this.baseResponseMs = null; // ... when its response began to arrive
    this.lastRequest = null;    // the last range's { requestedAt, respondedAt }
    this.baseInMs = null;       // ... when its bytes were in
    this.openMs = null;         // ... when the decoder was open on it
  }

  setCap(bitsPerS) {
    this.capBitsPerS = bitsPerS;
    if (this.dec.s) this.mod._mc_set_rate(this.dec.s, bitsPerS > 0 ? bitsPerS / 8 : 0, now());
  }
  setLimits(targetKg, budget = 0) {
    this.limits = { targetKg, budget };
    this.mod._mc_set_limits(this.dec.s, targetKg, budget);
    this.poke();
  }
  stop() { this.mod._mc_request_stop(this.dec.s); this.poke(); }
  continueRun() { this.mod._mc_continue(this.dec.s); this.poke(); }
  cancel() { this.cancelled = true; this.poke(); }
  poke() { if (this.wake) { const w = this.wake; this.wake = null; w(); } }

  // Pacing as the native client's (client/http_stream.cpp): a read that ran ahead of the cap
  // takes its bytes from the bucket and waits until the debt is repaid (wait_for(0)).
  async pace(n) {
    const s = this.dec.s, m = this.mod;
    if (!(this.capBitsPerS > 0)) return;
    m._mc_take(s, n, now());
    for (let w; (w = m._mc_wait_for(s, 0, now())) > 0 && !this.cancelled;) await sleep(w);
  }

  // The prefetched request for [begin, end), if there is one (each is taken once).
  async takePrefetched(begin, end) {
    const p = this.prefetch;
    if (!p) return null;
    let r = null;
    if (p.probe && p.probe.begin === begin && p.probe.end === end) {
      r = p.probe;
      p.probe = null;
    } else if (p.base && begin === kIndexProbeBytes) {
      const base = await p.base;
      p.base = null;
      if (base && base.end === end) r = base;
    }
    if (!p.probe && !p.base) this.prefetch = null;
    return r;
  }

  // Bytes [begin, end) of the file by one range request.
  async get(begin, end) {
    let started = now();
    let resp, early = null;
    try {
      early = await this.takePrefetched(begin, end);
      if (early) {
        started = early.requestedAt / 1000;
        resp = await early.response;
        this.lastRequest = early;
      } else {
        const requestedAt = performance.now();
        resp = await fetch(this.url, { headers: { Range: `bytes=${begin}-${end - 1}` }, cache: 'no-store' });
        this.lastRequest = { requestedAt, respondedAt: performance.now() };
      }
    } catch (e) {
      throw new StreamError(`cannot fetch ${this.url}: ${e.message}`);
    }
    ++this.requests;
    const what = `${this.url} (bytes ${begin}-${end - 1})`;
    if (resp.status === 200) {
      throw new StreamError(`the server ignored the Range request and answered HTTP 200 for ${what}`);
    }
    if (resp.status === 416) throw new StreamError(`HTTP 416 for ${what}: the file is shorter than its index says`);
    if (resp.status !== 206) throw new StreamError(`HTTP ${resp.status} ${resp.statusText} for ${what}`);
    const range = /bytes (\d+)-(\d+)\/(\d+)/.exec(resp.headers.get('Content-Range') || '');
    if (!range || Number(range[1]) !== begin) throw new StreamError(`bad Content-Range for ${what}`);
    const validator = `${resp.headers.get('ETag') || resp.headers.get('Last-Modified') || ''}/${range[3]}`;
    if (this.validator !== null && validator !== this.validator) {
      throw new StreamError(`${this.url} changed between requests`);
    }
    this.validator = validator;
    this.total = Number(range[3]);
    const want = Math.min(end, this.total) - begin;
    const out = new Uint8Array(want);
    const reader = resp.body.getReader();
    let got = 0;
    for (;;) {
      const { done, value } = await reader.read();
      if (done) break;
      if (got + value.length > want) throw new StreamError(`${what}: more bytes than asked for`);
      if (!early) await this.pace(value.length);
      out.set(value, got);
      got += value.length;
      this.wireBytes += value.length;
    }
    if (got !== want) throw new StreamError(`${what}: short response (${got} of ${want} bytes)`);
    if (early && this.capBitsPerS > 0) {
      // The cap's link carried the prefetched ranges back to back from their requests on,
      // whatever the page was doing meanwhile: their bytes are in once it is through them.
      this.linkFreeAt = Math.max(this.linkFreeAt, started) + got * 8 / this.capBitsPerS;
      if (this.linkFreeAt > now()) await sleep(this.linkFreeAt - now());
    }
    if (!early || this.capBitsPerS > 0) {
      // Without a cap, a prefetched range's time says nothing about the link (its bytes
      // waited for the page): it is left out of the measured bandwidth.
      this.busySeconds += now() - started;
      this.busyBytes += got;
    }
    return out;
  }

  // Header, index and base packet; the decoder is open afterwards.
  async openBase() {
    this.setCap(this.capBitsPerS);
    let head = await this.get(0, kIndexProbeBytes);
    const need = this.dec.headerSize(head);
    if (need < 0) throw new StreamError(`${this.url} is not a mocast stream: ${this.dec.error()}`);
    if (need > head.length) head = concat(head, await this.get(head.length, need));
    try {
      this.dec.readIndex(head);
    } catch (e) {
      throw new StreamError(`${this.url} is not a mocast stream: ${e.message}`);
    }
    if (this.dec.fileBytes > this.total) {
      throw new StreamError(`${this.url} has ${this.total} bytes, its index says ${this.dec.fileBytes} (a truncated file)`);
    }
    const baseEnd = this.dec.baseEnd;
    const base = head.length >= baseEnd ? head.subarray(0, baseEnd) : concat(head, await this.get(head.length, baseEnd));
    this.baseInMs = performance.now();
    this.baseRequestMs = this.lastRequest.requestedAt;
    this.baseResponseMs = this.lastRequest.respondedAt;
    this.dec.open(base, this.k1, this.k2);
    this.mod._mc_set_limits(this.dec.s, this.limits.targetKg, this.limits.budget);
    this.bytes = baseEnd;
    this.openMs = performance.now();
  }

  skipping() { return this.k1 > 1 || this.k2 > 1; }

  // The payload of chunk c: the whole section, or with k1/k2 the header probe and the lanes
  // received, laid into a section-sized buffer (the rest is never read).
  async fetchChunk(c, probe) {
    const off = this.dec.chunkOffset(c), len = this.dec.chunkLength(c);
    if (!this.skipping()) return { section: await this.get(off, off + len), size: len };
    const section = new Uint8Array(len);
    section.set(probe, 0);
    for (const [b, e] of this.dec.chunkRanges(c, probe)) {
      const from = Math.max(b, probe.length);
      if (from < e) section.set(await this.get(off + from, off + e), from);
    }
    return { section, size: this.mod._mc_sent_size(this.dec.s, c) };
  }

  // Runs the refinement loop until the policy ends the run; then waits for continue / new
  // limits and goes on, until cancelled or complete. onEnd(reason) is called at each end.
  async refine(onPayload, onEnd) {
    const m = this.mod;
    for (;;) {
      if (this.cancelled) return;
      const c = m._mc_next_chunk(this.dec.s);
      let probe = null, size = c < this.dec.chunkCount ? this.dec.chunkLength(c) : 0;
      if (c < this.dec.chunkCount && this.skipping() && (this.limits.budget > 0)) {
        const off = this.dec.chunkOffset(c);
        probe = await this.get(off, off + Math.min(size, m._mc_chunk_probe_bytes()));
        this.dec.chunkRanges(c, probe);
        size = m._mc_sent_size(this.dec.s, c);
      }
      const end = m._mc_run_next(this.dec.s, size);
      if (end !== 0) {
        const name = m.UTF8ToString(m._mc_end_name(end));
        onEnd(name);
        if (name === 'complete') return;
        await new Promise((r) => { this.wake = r; });  // continue, new limits or cancel
        continue;
      }
      if (this.skipping() && !probe) {
        const off = this.dec.chunkOffset(c);
        probe = await this.get(off, off + Math.min(size, m._mc_chunk_probe_bytes()));
      }
      const { section, size: payload } = await this.fetchChunk(c, probe);
      if (this.cancelled) return;
      this.dec.addChunk(section);
      m._mc_run_sent(this.dec.s, payload);
      this.bytes += payload;
      onPayload(c);
    }
  }
}

function concat(a, b) {
  const out = new Uint8Array(a.length + b.length);
  out.set(a, 0);
  out.set(b, a.length);
  return out;
}

// The decoder module, loaded once per page.
let modulePromise = null;
export function loadModule() {
  if (!modulePromise) modulePromise = globalThis.mocastDecoderModule || globalThis.createMocastDecoder();
  return modulePromise;
}
