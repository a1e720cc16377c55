// Decodes a LAZ file with @loaders.gl/las's two LAZ decoders and prints what they see as JSON:
//   "lazrs": laz-rs (a Rust implementation of LASzip, WASM), independent of laz-perf, and
//   "lazperf": the laz-perf build bundled in @loaders.gl/las.
// Each gives the point count and every point's position (float64), intensity and class.
// Used by tests/integration/laz_input_test.cpp. Usage: node read_laz.mjs FILE.laz
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import { parse } from '@loaders.gl/core';
import { LAZPerfLoader, LAZRsLoader } from '@loaders.gl/las';

// LAZRsLoader fetches its WASM from a URL next to the module, which Node's fetch cannot read
// from disk; initialise the same module from the file's bytes first.
const dist = path.dirname(createRequire(import.meta.url).resolve('@loaders.gl/las'));
const lazRs = path.join(dist, 'libs', 'laz-rs-wasm');
const init = (await import(path.join(lazRs, 'laz_rs_wasm.js'))).default;
await init({ module_or_path: readFileSync(path.join(lazRs, 'laz_rs_wasm_bg.wasm')) });

const buf = readFileSync(process.argv[2]);
const out = {};
for (const [name, loader] of [['lazrs', LAZRsLoader], ['lazperf', LAZPerfLoader]]) {
  try {
    const data = await parse(buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength), loader, { worker: false, las: { skip: 1, fp64: true } });
    out[name] = {
      count: data.header.vertexCount,
      position: Array.from(data.attributes.POSITION.value),
      intensity: Array.from(data.attributes.intensity.value),
      classification: Array.from(data.attributes.classification.value),
    };
  } catch (e) {
    out[name] = { error: String(e && e.message ? e.message : e) };
  }
}
process.stdout.write(JSON.stringify(out));
