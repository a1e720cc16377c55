// LAS point clouds (ASPRS LAS 1.4 R15): a streaming reader for LAS 1.0-1.4 and point formats
// 0-10, and a writer for LAS 1.4 (formats 6, 7, 8) and LAS 1.2 (formats 0-3), written by hand
// because Debian 12 packages no LAS library. CRSs (WKT or GeoTIFF keys) are interpreted by
// products/raster_io (GDAL/OSR). LAZ is read through products/laz_io (laz-perf).
//
// Coordinates stay in the file's CRS and units (feet in autzen_trim.las): LasHeader::crs gives
// the horizontal and vertical unit sizes for converting to metres.
//
// By concept: las_point.h (point formats, the point record, the limits of each format),
// las_extra_bytes.h (per-point extra bytes), las_header.h (header block, VLRs, CRS),
// las_reader.h, las_writer.h; las_codec.h is the byte-level codec they share.
#pragma once

#include "products/las_extra_bytes.h"
#include "products/las_header.h"
#include "products/las_point.h"
#include "products/las_reader.h"
#include "products/las_writer.h"
