#!/usr/bin/python3
"""Seeds of fuzz_las, made when the fuzzer runs (scripts/fuzz.sh): the first 20 points of the
PDAL Autzen files in tests/data/real/ (LAS 1.2 format 3, LAS 1.4 format 7; provenance and
licence in tests/data/real/README.md), with the point counts in their headers set to 20 and
no EVLRs. The bounds are left as the full files have them.

  /usr/bin/python3 tests/fuzz/make_las_seeds.py OUTDIR
"""
import os
import struct
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def cut(src, dst, n):
    b = bytearray(open(src, "rb").read())
    offset = int.from_bytes(b[96:100], "little")
    record = int.from_bytes(b[105:107], "little")
    out = b[:offset + n * record]
    struct.pack_into("<I", out, 107, n)  # legacy point count
    for k in range(5):
        struct.pack_into("<I", out, 111 + 4 * k, n if k == 0 else 0)
    if b[25] >= 4:  # LAS 1.4: no EVLRs, 64-bit counts
        struct.pack_into("<QI", out, 235, 0, 0)
        struct.pack_into("<Q", out, 247, n)
        for k in range(15):
            struct.pack_into("<Q", out, 255 + 8 * k, n if k == 0 else 0)
    with open(dst, "wb") as f:
        f.write(out)


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    real = os.path.join(ROOT, "tests", "data", "real")
    cut(os.path.join(real, "autzen_trim.las"), os.path.join(out, "autzen_12_fmt3_20pts.las"), 20)
    cut(os.path.join(real, "autzen_trim_7.las"), os.path.join(out, "autzen_14_fmt7_20pts.las"), 20)


if __name__ == "__main__":
    main()
