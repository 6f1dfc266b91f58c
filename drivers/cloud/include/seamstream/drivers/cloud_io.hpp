// Point cloud files: PLY (ascii, binary little endian), PCD (ascii, binary, binary_compressed),
// XYZ text. Readers stream point by point (PCD binary_compressed, stored field by field, is read
// whole); writers stream and patch the point count at close.
//
// Memory follows the bytes read, never a header's claim: a regular file's header may not declare
// more points than its size can hold (binary: a record a point; text: two bytes a value), a pipe's
// or FIFO's count is trusted only as the data arrives, and a binary_compressed payload, which is
// decompressed whole, is read in growing pieces and capped at 1 GiB uncompressed.
//
// Every scalar property besides x, y, z is carried as an opaque per-point record ("extras")
// whose layout is the input's own binary types, so a reduction can write them back unchanged.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "seamstream/core/types.hpp"

namespace seamstream::io {

enum class Format { kPlyAscii, kPlyBinary, kPcdAscii, kPcdBinary, kPcdCompressed, kXyz };
const char* format_name(Format f);

/// Scalar type of a property: 'F' float, 'I' signed, 'U' unsigned, with its size in bytes.
struct ScalarType {
  char kind = 'F';
  std::uint8_t size = 4;
  bool operator==(const ScalarType& o) const { return kind == o.kind && size == o.size; }
};

struct Property {
  std::string name;
  ScalarType type;
  std::size_t offset = 0;  ///< offset inside the extras record
};

struct CloudInfo {
  Format format = Format::kXyz;
  std::size_t points = 0;        ///< declared (0 for XYZ: unknown)
  std::size_t width = 0, height = 1;
  bool organized = false;        ///< height > 1: each row is one scanline
  std::vector<Property> extras;  ///< carried properties, in input order
  std::size_t extras_stride = 0; ///< bytes per point of the extras record
  int scan_property = -1;        ///< index in extras of a 'profile' / 'scanline' property, or -1
  int intensity_property = -1;   ///< index in extras of 'intensity', or -1
  std::vector<std::string> skipped;  ///< non-scalar properties not carried (PCD COUNT > 1)
  /// "mm" or "m" when a header comment names the unit (PCD "# units mm", PLY "comment units m";
  /// see unit_in_comment), else empty: the file does not say.
  std::string units;
};

/// The length unit a header comment names: "units" or "unit", an optional ':' or '=', then mm /
/// millimetre(s) / millimeter(s) or m / metre(s) / meter(s), in any case. "mm", "m", or empty.
std::string unit_in_comment(const std::string& comment);

class CloudReader {
 public:
  virtual ~CloudReader() = default;
  /// Opens and parses the header; null with *err set (a full sentence naming the file) on failure.
  static std::unique_ptr<CloudReader> open(const std::string& path, std::string* err);

  const CloudInfo& info() const { return info_; }

  /// Reads up to max points: coordinates into pts (intensity from an 'intensity' property, tag 0),
  /// the extras record of each into extras (info().extras_stride bytes each; may be null when
  /// the stride is 0). Returns the number read, 0 at the end, or -1 with *err set.
  virtual long read(Point* pts, unsigned char* extras, std::size_t max, std::string* err) = 0;

  /// Bytes of the file consumed so far, and its size (for a progress line).
  virtual std::uint64_t position() const = 0;
  std::uint64_t file_size() const { return file_size_; }

 public:  // filled in by the format's opener
  CloudInfo info_;
  std::uint64_t file_size_ = 0;
};

/// Value of an extras property as double (for scanline splitting and labels).
double extra_value(const unsigned char* record, const Property& p);

class CloudWriter {
 public:
  /// Binary PLY, or binary PCD when the name ends in ".pcd". Properties: x y z (float), class
  /// (uchar), then the given extras with their types. A name ending in ".xyz" gets text, "x y z"
  /// a line, the coordinates only (no class, no extras). `units` (the unit of the coordinates
  /// written, "mm" or "m"; empty: not said) goes into the header as a comment ("# units mm",
  /// "comment units mm") that CloudReader reads back into CloudInfo::units.
  static std::unique_ptr<CloudWriter> create(const std::string& path, const std::vector<Property>& extras,
                                             std::string* err, bool with_class = true, const std::string& units = "mm");
  ~CloudWriter();
  /// Appends points; extras may be null when there are no extras.
  bool write(const Point* pts, const std::uint8_t* cls, const unsigned char* extras, std::size_t n,
             std::string* err);
  /// Patches the point count into the header, closes, and renames the file into place: until
  /// then the points go to PATH.tmp.PID, so an interrupted or failed run never leaves a damaged
  /// PATH (an existing non-regular PATH, /dev/null or a FIFO, is written in place). Must be called
  /// for a valid file; without it the temporary file is removed.
  bool close(std::string* err);
  std::uint64_t written() const { return count_; }

 private:
  CloudWriter() = default;
  std::FILE* f_ = nullptr;
  bool pcd_ = false;
  bool xyz_ = false;
  bool with_class_ = true;
  std::string path_;
  std::string tmp_;  // where the points go until close(); empty: written in place
  std::vector<Property> extras_;
  std::size_t stride_ = 0;
  long count_pos_ = 0, width_pos_ = 0;
  std::uint64_t count_ = 0;
  std::vector<unsigned char> buf_;
};

}  // namespace seamstream::io
