// Decompresses a LAZ file into a plain LAS file with laz-perf (hobuinc's LASzip-compatible
// codec compiled to WASM; npm package pinned by package-lock.json beside this file). Called by
// products/laz_io.cpp, never by hand:
//   node laz_to_las.mjs --node-modules DIR INPUT.laz OUTPUT.las
// DIR is the node_modules directory that holds laz-perf.
//
// The output is the input with only what the compression changed undone: the public header and
// the VLRs are copied byte for byte, except that the compression bits (7 and 6) of the point
// format byte are cleared, the 'laszip encoded' VLR is dropped (VLR count and offset to point
// data fixed up), the points are laz-perf's decoded records, and EVLRs (LAS 1.4) or the waveform
// record (LAS 1.3) follow the points with their header offsets moved accordingly.
//
// Exit status: 0 done; 1 usage; 2 the input is not readable LAZ; 3 laz-perf is missing or
// failed. The reason is one line on stderr, lower case, without the file name (the caller adds
// it). laz-perf's WASM heap is limited to 2 GiB and holds the whole compressed file, so inputs
// above kMaxInputBytes are refused rather than left to fail inside the codec.
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';

const kMaxInputBytes = 1800 * 1024 * 1024;
const kLaszipUserId = 'laszip encoded';
const kLaszipRecordId = 22204;
const kVlrHeaderBytes = 54;
const kEvlrHeaderBytes = 60;
const kPointsPerBlock = 65536;

class Failure extends Error {
  constructor(message, status) {
    super(message);
    this.status = status;
  }
}
const input = (message) => new Failure(message, 2);
// laz-perf is built without C++ exception support: a codec error reaches JS as a pointer and a
// note about that build option, which says nothing to a user.
const codecError = (e) => {
  const text = String(e && e.message ? e.message : e);
  return /exception catching is disabled/i.test(text) ? 'the decoder raised an error (damaged compressed data)' : text;
};

function parseArgs(argv) {
  if (argv.length !== 4 || argv[0] !== '--node-modules')
    throw new Failure('usage: node laz_to_las.mjs --node-modules DIR INPUT.laz OUTPUT.las', 1);
  return { nodeModules: argv[1], inPath: argv[2], outPath: argv[3] };
}

function loadLazPerf(nodeModules) {
  const dir = path.resolve(nodeModules, 'laz-perf');
  if (!fs.existsSync(path.join(dir, 'package.json')))
    throw new Failure(`laz-perf is not installed in ${path.resolve(nodeModules)} (run scripts/install-deps.sh)`, 3);
  const require = createRequire(import.meta.url);
  const { version } = require(path.join(dir, 'package.json'));
  return { createLazPerf: require(dir).createLazPerf, version };
}

function readExactly(fd, buf, offset, length, position) {
  let done = 0;
  while (done < length) {
    const n = fs.readSync(fd, buf, offset + done, Math.min(length - done, 1 << 26), position + done);
    if (n === 0) throw input(`the file ends at byte ${position + done}, inside a block of ${length} bytes at byte ${position}`);
    done += n;
  }
}

function writeAll(fd, buf) {
  let done = 0;
  while (done < buf.length) done += fs.writeSync(fd, buf, done, buf.length - done);
}

// The header fields that locate things (LAS 1.4 R15 Table 3), checked against the file size.
function parseLayout(fd, fileSize) {
  if (fileSize < 227) throw input(`the file is ${fileSize} bytes, shorter than a LAS header (227 bytes)`);
  const head = Buffer.alloc(Math.min(fileSize, 375));
  readExactly(fd, head, 0, head.length, 0);
  if (head.toString('latin1', 0, 4) !== 'LASF') throw input("no 'LASF' signature: not a LAS/LAZ file");
  const h = {
    versionMinor: head.readUInt8(25),
    headerSize: head.readUInt16LE(94),
    pointOffset: head.readUInt32LE(96),
    vlrCount: head.readUInt32LE(100),
    formatByte: head.readUInt8(104),
    recordLength: head.readUInt16LE(105),
    globalEncoding: head.readUInt16LE(6),
  };
  h.count = BigInt(head.readUInt32LE(107));
  h.waveformStart = 0n;
  h.evlrStart = 0n;
  h.evlrCount = 0;
  if (h.versionMinor >= 3 && h.headerSize >= 235) h.waveformStart = head.readBigUInt64LE(227);
  if (h.versionMinor >= 4 && h.headerSize >= 375) {
    h.evlrStart = head.readBigUInt64LE(235);
    h.evlrCount = head.readUInt32LE(243);
    const count64 = head.readBigUInt64LE(247);
    if (count64 !== 0n) h.count = count64;
  }
  if (h.headerSize < 227 || h.headerSize > fileSize || h.pointOffset < h.headerSize || h.pointOffset > fileSize)
    throw input(`header_size = ${h.headerSize}, offset_to_point_data = ${h.pointOffset} bytes do not fit the file (${fileSize} bytes)`);
  const header = Buffer.alloc(h.pointOffset);
  readExactly(fd, header, 0, h.pointOffset, 0);
  h.bytes = header;
  h.vlrs = [];
  let at = h.headerSize;
  for (let i = 0; i < h.vlrCount; ++i) {
    if (at + kVlrHeaderBytes > h.pointOffset) throw input(`VLR ${i} of ${h.vlrCount} runs past offset_to_point_data = ${h.pointOffset} bytes`);
    const userId = header.toString('latin1', at + 2, at + 18).replace(/\0.*$/s, '');
    const recordId = header.readUInt16LE(at + 18);
    const length = kVlrHeaderBytes + header.readUInt16LE(at + 20);
    if (at + length > h.pointOffset) throw input(`VLR ${i} '${userId}' ${recordId} runs past offset_to_point_data = ${h.pointOffset} bytes`);
    h.vlrs.push({ userId, recordId, start: at, length });
    at += length;
  }
  h.vlrEnd = at;
  return h;
}

// The bytes after the point data that must follow the decoded points: the EVLRs of LAS 1.4, or
// the waveform data packet record of LAS 1.3 (which runs to the end of the file).
function tailRange(h, fileSize) {
  const size = BigInt(fileSize);
  if (h.versionMinor >= 4 && h.evlrCount > 0) {
    if (h.evlrStart < BigInt(h.pointOffset) || h.evlrStart > size)
      throw input(`start_of_first_evlr = ${h.evlrStart} bytes lies outside the file (${fileSize} bytes)`);
    return { start: h.evlrStart, end: size };
  }
  if (h.versionMinor === 3 && h.waveformStart > BigInt(h.pointOffset) && (h.globalEncoding & 2)) {
    if (h.waveformStart > size)
      throw input(`start_of_waveform_data_packet_record = ${h.waveformStart} bytes lies beyond the end of the file (${fileSize} bytes)`);
    return { start: h.waveformStart, end: size };
  }
  return null;
}

// EVLR headers walked up to the end of the file: the count must be there (truncation check).
function checkEvlrs(fd, h, tail) {
  if (!tail || h.versionMinor < 4 || h.evlrCount === 0) return;
  let at = tail.start;
  const rec = Buffer.alloc(kEvlrHeaderBytes);
  for (let i = 0; i < h.evlrCount; ++i) {
    if (at + BigInt(kEvlrHeaderBytes) > tail.end) throw input(`EVLR ${i} of ${h.evlrCount} starts at byte ${at}, beyond the end of the file (truncated EVLRs)`);
    readExactly(fd, rec, 0, kEvlrHeaderBytes, Number(at));
    at += BigInt(kEvlrHeaderBytes) + rec.readBigUInt64LE(20);
    if (at > tail.end) throw input(`EVLR ${i} of ${h.evlrCount} ends at byte ${at}, beyond the end of the file (truncated EVLRs)`);
  }
  tail.end = at;
}

// Compressed point data starts with the int64 offset of LASzip's chunk table (-1: stored in the
// last 8 bytes), which sits after the last chunk: a truncated file cannot hold it.
function checkChunkTable(fd, h, laszip, fileSize, dataEnd) {
  const compressor = h.bytes.readUInt16LE(laszip.start + kVlrHeaderBytes);
  if (compressor !== 2 && compressor !== 3) return;  // 2, 3: chunked (pointwise, layered)
  if (h.count === 0n) return;
  const b = Buffer.alloc(8);
  if (h.pointOffset + 8 > fileSize) throw input(`the file ends at byte ${fileSize}, before the chunk table offset at byte ${h.pointOffset} (truncated LAZ)`);
  readExactly(fd, b, 0, 8, h.pointOffset);
  let table = b.readBigInt64LE(0);
  if (table === -1n) {
    readExactly(fd, b, 0, 8, fileSize - 8);
    table = b.readBigInt64LE(0);
  }
  if (table < BigInt(h.pointOffset + 8) || table + 8n > dataEnd)
    throw input(`the LASzip chunk table offset (${table} bytes) lies outside the compressed points (bytes ${h.pointOffset + 8}-${dataEnd}): truncated or damaged LAZ`);
}

async function convert({ nodeModules, inPath, outPath }) {
  const lazPerf = loadLazPerf(nodeModules);
  let fd;
  try {
    fd = fs.openSync(inPath, 'r');
  } catch (e) {
    throw input(`cannot open: ${e.message}`);
  }
  const fileSize = fs.fstatSync(fd).size;
  const h = parseLayout(fd, fileSize);
  const laszip = h.vlrs.find((v) => v.userId === kLaszipUserId && v.recordId === kLaszipRecordId);
  if (!laszip) throw input(`no '${kLaszipUserId}' VLR ${kLaszipRecordId}: not a LASzip-compressed file`);
  if ((h.formatByte & 0xc0) === 0) throw input(`point_data_format = ${h.formatByte} has no compression bit (7 or 6) although a '${kLaszipUserId}' VLR is present`);
  const format = h.formatByte & 0x3f;
  const tail = tailRange(h, fileSize);
  checkEvlrs(fd, h, tail);
  checkChunkTable(fd, h, laszip, fileSize, tail ? tail.start : BigInt(fileSize));
  if (fileSize > kMaxInputBytes)
    throw input(`the file is ${fileSize} bytes; laz-perf's 2 GiB WASM heap takes LAZ files up to ${kMaxInputBytes} bytes`);
  if (h.count * BigInt(h.recordLength) > BigInt(Number.MAX_SAFE_INTEGER)) throw input(`point count ${h.count} is too large`);
  const count = Number(h.count);

  let LazPerf;
  try {
    LazPerf = await lazPerf.createLazPerf();
  } catch (e) {
    throw new Failure(`laz-perf ${lazPerf.version} failed to start: ${e && e.message ? e.message : e}`, 3);
  }
  const filePtr = LazPerf._malloc(fileSize);
  const pointPtr = LazPerf._malloc(h.recordLength);
  if (!filePtr || !pointPtr) throw new Failure(`laz-perf cannot allocate ${fileSize} bytes for the file`, 3);
  readExactly(fd, LazPerf.HEAPU8, filePtr, fileSize, 0);
  const reader = new LazPerf.LASZip();
  const out = fs.openSync(outPath, 'w');
  try {
    try {
      reader.open(filePtr, fileSize);
    } catch (e) {
      throw input(`laz-perf ${lazPerf.version} cannot open it: ${codecError(e)}`);
    }
    if (reader.getPointFormat() !== format || reader.getPointLength() !== h.recordLength || reader.getCount() !== count)
      throw input(`laz-perf reads point format ${reader.getPointFormat()}, ${reader.getPointLength()}-byte records, ${reader.getCount()} points where the header says ${format}, ${h.recordLength}, ${count}`);

    const removed = laszip.length;
    const header = Buffer.concat([h.bytes.subarray(0, laszip.start), h.bytes.subarray(laszip.start + removed)]);
    const newPointOffset = h.pointOffset - removed;
    header.writeUInt32LE(newPointOffset, 96);
    header.writeUInt32LE(h.vlrCount - 1, 100);
    header.writeUInt8(format, 104);
    const newTailStart = BigInt(newPointOffset) + BigInt(count) * BigInt(h.recordLength);
    if (tail) {
      const shift = (v) => (v >= tail.start && v < tail.end ? v - tail.start + newTailStart : v);
      if (h.versionMinor >= 3 && h.headerSize >= 235) header.writeBigUInt64LE(shift(h.waveformStart), 227);
      if (h.versionMinor >= 4 && h.headerSize >= 375) header.writeBigUInt64LE(shift(h.evlrStart), 235);
    }
    writeAll(out, header);

    const block = Buffer.alloc(Math.min(Math.max(count, 1), kPointsPerBlock) * h.recordLength);
    for (let done = 0; done < count; ) {
      const n = Math.min(kPointsPerBlock, count - done);
      for (let i = 0; i < n; ++i) {
        try {
          reader.getPoint(pointPtr);
        } catch (e) {
          throw input(`laz-perf ${lazPerf.version} fails at point ${done + i} of ${count}: ${codecError(e)}`);
        }
        block.set(LazPerf.HEAPU8.subarray(pointPtr, pointPtr + h.recordLength), i * h.recordLength);
      }
      writeAll(out, block.subarray(0, n * h.recordLength));
      done += n;
    }
    if (tail) {
      const bytes = Number(tail.end - tail.start);
      const buf = Buffer.alloc(bytes);
      readExactly(fd, buf, 0, bytes, Number(tail.start));
      writeAll(out, buf);
    }
  } finally {
    reader.delete();
    LazPerf._free(filePtr);
    LazPerf._free(pointPtr);
    fs.closeSync(out);
    fs.closeSync(fd);
  }
}

try {
  await convert(parseArgs(process.argv.slice(2)));
} catch (e) {
  const status = e instanceof Failure ? e.status : 3;
  const message = e instanceof Failure ? e.message : `unexpected failure: ${e && e.stack ? e.stack : e}`;
  process.stderr.write(message.replace(/\s*\n\s*/g, '; ') + '\n');
  process.exitCode = status;
}
