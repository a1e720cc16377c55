#!/usr/bin/python3
"""An independent check of a LAS file's header, VLRs and points against the ASPRS LAS
specifications (1.2, and 1.4 R15), written from the specification's field rules, not from
photongate's reader (products/las_reader.cpp, las_header.cpp), so the two can disagree.

  /usr/bin/python3 tests/support/las_spec_check.py FILE.las [...]

Prints one line per violation ("FILE: field: problem") and exits 1 if there is any, else 0;
"note:" lines report what the specification does not define but is not an error here (a file
creation date of 0/0).
Uncompressed LAS only; waveform packets are not supported (the check says so).
"""
import math
import struct
import sys

# Point format: (minimum record length, legacy core?)  (R15 Tables 7-17)
FORMATS = {0: 20, 1: 28, 2: 26, 3: 34, 4: 57, 5: 63, 6: 30, 7: 36, 8: 38, 9: 59, 10: 67}
HEADER_SIZE = {0: 227, 1: 227, 2: 227, 3: 235, 4: 375}
# Extra Bytes data types (R15 Table 24): size in bytes of types 1-10 (1-based).
EB_SIZE = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 8, 8: 8, 9: 4, 10: 8}


def ascii_padded(raw):
    """The spec's char[N] fields: ASCII, then NUL padding only."""
    text, _, pad = raw.partition(b"\0")
    return all(32 <= c < 127 for c in text) and all(c == 0 for c in pad)


notes = []


def check(path):
    problems = []

    def bad(field, why):
        problems.append(f"{path}: {field}: {why}")

    with open(path, "rb") as f:
        b = f.read()
    if len(b) < 227:
        bad("header", f"{len(b)} bytes, shorter than any LAS header")
        return problems
    u8 = lambda o: b[o]
    u16 = lambda o: struct.unpack_from("<H", b, o)[0]
    u32 = lambda o: struct.unpack_from("<I", b, o)[0]
    u64 = lambda o: struct.unpack_from("<Q", b, o)[0]
    f64 = lambda o: struct.unpack_from("<d", b, o)[0]
    if b[0:4] != b"LASF":
        bad("file_signature", f"{b[0:4]!r}, must be 'LASF'")
        return problems
    major, minor = u8(24), u8(25)
    if major != 1 or minor not in HEADER_SIZE:
        bad("version", f"{major}.{minor}: LAS 1.0-1.4 only")
        return problems
    genc = u16(6)
    if genc >> 5:
        bad("global_encoding", f"0x{genc:04x}: bits 5-15 are reserved and must be 0")
    for name, off in (("system_identifier", 26), ("generating_software", 58)):
        if not ascii_padded(b[off:off + 32]):
            bad(name, "must be ASCII followed by NUL padding")
    day, year = u16(90), u16(92)
    if day == 0 and year == 0:
        # photongate writes no date so that equal inputs give equal bytes (docs/products.md);
        # the specification has no "unknown" value, so it is reported, not failed.
        notes.append(f"{path}: file_creation_day_of_year/year: 0/0 (no date written)")
    else:
        if not (1 <= day <= 366):
            bad("file_creation_day_of_year", f"{day}, must be 1-366")
        if not (1990 <= year <= 2100):
            bad("file_creation_year", f"{year}, not a plausible year")
    hsize, offset, nvlr = u16(94), u32(96), u32(100)
    if hsize != HEADER_SIZE[minor]:
        bad("header_size", f"{hsize}, LAS 1.{minor} defines {HEADER_SIZE[minor]}")
    fmt_byte, rec_len = u8(104), u16(105)
    fmt = fmt_byte & 0x3F
    if fmt_byte & 0xC0:
        bad("point_data_format", f"{fmt_byte}: bits 6-7 set (a compressed LAZ file, not LAS)")
    max_fmt = 10 if minor >= 4 else (5 if minor == 3 else (3 if minor == 2 else 1))
    if fmt not in FORMATS or fmt > max_fmt:
        bad("point_data_format", f"{fmt}, LAS 1.{minor} defines 0-{max_fmt}")
        return problems
    if rec_len < FORMATS[fmt]:
        bad("point_data_record_length", f"{rec_len}, format {fmt} needs at least {FORMATS[fmt]}")
        return problems
    if fmt >= 6 and not genc & 0x10:
        bad("global_encoding", "point formats 6-10 require the WKT bit (4)")
    if fmt not in (4, 5, 9, 10) and genc & 0x06:
        bad("global_encoding", "waveform bits (1, 2) set without a waveform point format")
    legacy_count = u32(107)
    legacy_by_return = [u32(111 + 4 * i) for i in range(5)]
    scale = [f64(131 + 8 * i) for i in range(3)]
    offs = [f64(155 + 8 * i) for i in range(3)]
    mx = [f64(179 + 16 * i) for i in range(3)]
    mn = [f64(187 + 16 * i) for i in range(3)]
    for a, axis in enumerate("xyz"):
        if not (math.isfinite(scale[a]) and scale[a] != 0):
            bad(f"{axis}_scale_factor", f"{scale[a]}, must be finite and non-zero")
        if not math.isfinite(offs[a]):
            bad(f"{axis}_offset", f"{offs[a]}, must be finite")
    if minor >= 3 and u64(227):
        bad("start_of_waveform_data_packet_record", f"{u64(227)} without waveform data")
    count = legacy_count
    by_return = legacy_by_return + [0] * 10
    evlr_start = evlr_count = 0
    if minor >= 4:
        evlr_start, evlr_count = u64(235), u32(243)
        count = u64(247)
        by_return = [u64(255 + 8 * i) for i in range(15)]
        if fmt >= 6:
            if legacy_count:
                bad("legacy_number_of_point_records", f"{legacy_count}, must be 0 for point format {fmt}")
            if any(legacy_by_return):
                bad("legacy_number_of_points_by_return", "must be 0 for point formats 6-10")
        else:
            want = count if count <= 0xFFFFFFFF else 0
            if legacy_count != want:
                bad("legacy_number_of_point_records", f"{legacy_count}, must be {want}")
            if count <= 0xFFFFFFFF and legacy_by_return != by_return[:5]:
                bad("legacy_number_of_points_by_return", "must equal the first five of number_of_points_by_return")
        if evlr_count == 0 and evlr_start not in (0,):
            bad("start_of_first_extended_variable_length_record", f"{evlr_start} with no EVLRs")
    # VLRs between the header and the points.
    pos, vlrs, extra_bytes_total, has_wkt, has_geotiff = hsize, 0, None, False, False
    for k in range(nvlr):
        if pos + 54 > offset:
            bad("number_of_variable_length_records", f"{nvlr}, but VLR {k} would start at {pos}, past offset_to_point_data {offset}")
            break
        reserved, user, rid, length = u16(pos), b[pos + 2:pos + 18], u16(pos + 18), u16(pos + 20)
        if minor >= 4 and reserved != 0:
            bad(f"vlr[{k}].reserved", f"0x{reserved:04x}, must be 0")
        if not ascii_padded(user):
            bad(f"vlr[{k}].user_id", "must be ASCII followed by NUL padding")
        if not ascii_padded(b[pos + 22:pos + 54]):
            bad(f"vlr[{k}].description", "must be ASCII followed by NUL padding")
        body = b[pos + 54:pos + 54 + length]
        uid = user.rstrip(b"\0")
        if uid == b"LASF_Projection":
            has_wkt |= rid == 2112
            has_geotiff |= rid in (34735, 34736, 34737)
        if uid == b"LASF_Spec" and rid == 4:
            if length % 192:
                bad(f"vlr[{k}] (extra bytes)", f"record length {length} is not a multiple of 192")
            total = 0
            for e in range(length // 192):
                dtype, options = body[192 * e + 2], body[192 * e + 3]
                total += EB_SIZE.get(dtype, options) if dtype else options
            extra_bytes_total = total
        pos += 54 + length
        vlrs += 1
    if pos > offset:
        bad("offset_to_point_data", f"{offset}, inside the VLRs (they end at {pos})")
    if fmt >= 6 and not has_wkt:
        bad("vlr", "point formats 6-10 need an OGC WKT coordinate system VLR (LASF_Projection 2112)")
    if fmt >= 6 and has_geotiff:
        bad("vlr", "GeoTIFF key VLRs are not allowed with point formats 6-10")
    extra = rec_len - FORMATS[fmt]
    if extra_bytes_total is not None and extra_bytes_total != extra:
        bad("point_data_record_length", f"{rec_len}: the Extra Bytes VLR describes {extra_bytes_total} bytes, the record has {extra}")
    end = len(b) if evlr_count == 0 else evlr_start
    if offset + count * rec_len != end:
        bad("number_of_point_records", f"{count} x {rec_len} bytes from {offset} ends at {offset + count * rec_len}, the data ends at {end}")
        return problems
    if sum(by_return) != count:
        bad("number_of_points_by_return", f"sums to {sum(by_return)}, not the {count} points")
    # The points themselves: extents, return numbers, classes, scan angles.
    seen_return = [0] * 15
    lo, hi = [math.inf] * 3, [-math.inf] * 3
    for i in range(count):
        p = offset + i * rec_len
        xyz = struct.unpack_from("<3i", b, p)
        for a in range(3):
            v = xyz[a] * scale[a] + offs[a]
            lo[a], hi[a] = min(lo[a], v), max(hi[a], v)
        if fmt >= 6:
            rn, nr = b[p + 14] & 0x0F, b[p + 14] >> 4
            scan = struct.unpack_from("<h", b, p + 18)[0]
            if not -30000 <= scan <= 30000:
                bad(f"point[{i}].scan_angle", f"{scan}, must be -30000..30000 (0.006 deg)")
                break
        else:
            rn, nr = b[p + 14] & 0x07, (b[p + 14] >> 3) & 0x07
            if (b[p + 15] & 0x1F) > 31:
                bad(f"point[{i}].classification", "above 31")
            scan = struct.unpack_from("<b", b, p + 16)[0]
            if not -90 <= scan <= 90:
                bad(f"point[{i}].scan_angle_rank", f"{scan}, must be -90..90")
                break
        if not 1 <= rn <= nr:
            bad(f"point[{i}].return_number", f"{rn} of {nr} returns: must be 1..number_of_returns")
            break
        seen_return[rn - 1] += 1
    limit = 15 if minor >= 4 else 5
    if seen_return[:limit] != by_return[:limit]:
        bad("number_of_points_by_return", f"{by_return[:limit]}, the points have {seen_return[:limit]}")
    if count:
        for a, axis in enumerate("XYZ"):
            half = 0.5 * abs(scale[a])
            if abs(mn[a] - lo[a]) > half or abs(mx[a] - hi[a]) > half:
                bad(f"min/max_{axis}", f"[{mn[a]}, {mx[a]}], the points span [{lo[a]}, {hi[a]}]")
    return problems


def main():
    problems = []
    for path in sys.argv[1:]:
        problems += check(path)
    for n in notes:
        print("note:", n)
    for p in problems:
        print(p)
    if not problems:
        print(f"ok: {len(sys.argv) - 1} file(s) follow the LAS specification")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
