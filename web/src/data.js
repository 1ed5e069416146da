// The replay's data: the runs as the Python side packed them (python/tandemlift/view/page.py),
// decoded once into one Float32Array per trace column, and the lookup of a time in them.

/** Base64 text to bytes. */
function base64Bytes(text) {
  const bin = atob(text);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

/** zlib-compressed bytes, inflated by the browser's own DecompressionStream. */
async function inflate(bytes) {
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

/**
 * The columns of one run. The packer stores each float32 column byte-shuffled (all first bytes,
 * then all second bytes, ...): smooth signals then share their high bytes, which deflate well.
 */
async function decodeColumns(packed) {
  const raw = await inflate(base64Bytes(packed.blob));
  const n = packed.n;
  const columns = {};
  packed.columns.forEach((name, k) => {
    const bytes = new Uint8Array(4 * n);
    const off = 4 * n * k;
    for (let j = 0; j < 4; j++) {
      const src = off + j * n;
      for (let i = 0; i < n; i++) bytes[4 * i + j] = raw[src + i];
    }
    columns[name] = new Float32Array(bytes.buffer);
  });
  return columns;
}

/** Every run of the page's payload with its columns decoded. */
export async function loadRuns(payload) {
  const runs = [];
  for (const packed of payload.runs) {
    const c = await decodeColumns(packed.trace);
    let envelope = null;
    if (packed.envelope) {
      // A decimated run: each bucket's start time, minima ("lo.NAME") and maxima ("hi.NAME").
      const e = await decodeColumns(packed.envelope);
      envelope = { t: e.t, lo: {}, hi: {} };
      for (const key of Object.keys(e)) {
        const [kind, name] = [key.slice(0, 3), key.slice(3)];
        if (kind === "lo.") envelope.lo[name] = e[key];
        else if (kind === "hi.") envelope.hi[name] = e[key];
      }
    }
    runs.push({ ...packed, c, n: packed.trace.n, envelope });
  }
  return runs;
}

/**
 * Where time `t` falls in a run: sample index `i` and the fraction `a` towards sample i + 1
 * (clamped to the run's ends). One object per run, reused every frame.
 */
export class Cursor {
  constructor(t) {
    this.t = t;
    this.i = 0;
    this.a = 0;
  }

  seek(time) {
    const t = this.t;
    const n = t.length;
    if (n < 2 || time <= t[0]) {
      this.i = 0;
      this.a = 0;
      return;
    }
    if (time >= t[n - 1]) {
      this.i = n - 1;
      this.a = 0;
      return;
    }
    // Playback moves forward a sample or two per frame: start from the last index.
    let i = this.i;
    if (i >= n - 1 || t[i] > time || t[i + 1] <= time) {
      let lo = 0;
      let hi = n - 1;
      while (hi - lo > 1) {
        const mid = (lo + hi) >> 1;
        if (t[mid] <= time) lo = mid;
        else hi = mid;
      }
      i = lo;
    }
    this.i = i;
    this.a = (time - t[i]) / (t[i + 1] - t[i]);
  }

  /** Column `col` at the cursor, linearly interpolated. */
  value(col) {
    const i = this.i;
    if (this.a === 0) return col[i];
    return col[i] + this.a * (col[i + 1] - col[i]);
  }

  /** Column `col` at the sample nearest the cursor (flags, modes). */
  nearest(col) {
    return col[this.a < 0.5 ? this.i : this.i + 1];
  }
}
