// Reads a LAS file with two independent public readers and prints what they see as JSON:
//   copc (LAS 1.0-1.4 header, VLRs, point records, extra bytes), and
//   @loaders.gl/las (LAS up to 1.3 only: it refuses 1.4 files, reported as "loaders_error").
// Used by tests/integration/las_independent_test.cpp. Usage: node read_las.mjs FILE.las
import { readFileSync } from 'node:fs';
import { Las, Getter } from 'copc';
import { parse } from '@loaders.gl/core';
import { LASLoader } from '@loaders.gl/las';

const file = process.argv[2];
const buf = readFileSync(file);
const header = Las.Header.parse(buf.subarray(0, 375));
const vlrs = await Las.Vlr.walk(Getter.create(file), header);
const text = (v) => (v ? Buffer.from(buf.subarray(v.contentOffset, v.contentOffset + v.contentLength)).toString('latin1').replace(/\0+$/, '') : null);
const wkt = text(Las.Vlr.find(vlrs, 'LASF_Projection', 2112));
const ebVlr = Las.Vlr.find(vlrs, 'LASF_Spec', 4);
const eb = ebVlr ? Las.ExtraBytes.parse(buf.subarray(ebVlr.contentOffset, ebVlr.contentOffset + ebVlr.contentLength)) : [];
const points = buf.subarray(header.pointDataOffset, header.pointDataOffset + header.pointCount * header.pointDataRecordLength);
const view = Las.View.create(points, header, eb);
const names = ['X', 'Y', 'Z', 'Intensity', 'ReturnNumber', 'NumberOfReturns', 'Classification', 'GpsTime', 'PointSourceId', 'ScanAngle'];
if (eb.length) names.push(...eb.map((e) => e.name));
const getters = Object.fromEntries(names.filter((n) => view.dimensions[n]).map((n) => [n, view.getter(n)]));
const copcPoints = [];
for (let i = 0; i < view.pointCount; ++i) {
  const p = {};
  for (const [n, g] of Object.entries(getters)) p[n] = g(i);
  copcPoints.push(p);
}
const out = {
  version: `${header.majorVersion}.${header.minorVersion}`,
  format: header.pointDataRecordFormat,
  count: header.pointCount,
  scale: header.scale,
  offset: header.offset,
  wkt,
  extra_bytes: eb.map((e) => e.name),
  points: copcPoints,
};
try {
  const data = await parse(buf, LASLoader, { worker: false, las: { skip: 1 } });
  const pos = data.attributes.POSITION.value;
  const n = pos.length / 3;
  out.loaders = { count: n, first: [pos[0], pos[1], pos[2]], last: [pos[3 * n - 3], pos[3 * n - 2], pos[3 * n - 1]] };
} catch (e) {
  out.loaders_error = String(e && e.message ? e.message : e);
}
process.stdout.write(JSON.stringify(out));
