#include "seamstream/drivers/cloud_io.hpp"

#include <lzf.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <regex>
#include <sstream>
#include <sys/stat.h>
#include <unistd.h>

namespace seamstream::io {

const char* format_name(Format f) {
  switch (f) {
    case Format::kPlyAscii: return "ply ascii";
    case Format::kPlyBinary: return "ply binary_little_endian";
    case Format::kPcdAscii: return "pcd ascii";
    case Format::kPcdBinary: return "pcd binary";
    case Format::kPcdCompressed: return "pcd binary_compressed";
    case Format::kXyz: return "xyz";
  }
  return "unknown";
}

namespace {

// One property of the file's record: where it is in the record, and where it goes.
struct Slot {
  ScalarType type;
  std::size_t src = 0;     // byte offset in the file record (binary) / token index (ascii)
  int target = -1;         // 0,1,2 = x,y,z; 3 = extra; -1 = skipped
  std::size_t dst = 0;     // offset in the extras record
  bool intensity = false;
};

double load(const unsigned char* p, ScalarType t) {
  switch (t.kind) {
    case 'F':
      if (t.size == 4) { float v; std::memcpy(&v, p, 4); return static_cast<double>(v); }
      if (t.size == 8) { double v; std::memcpy(&v, p, 8); return v; }
      break;
    case 'I':
      if (t.size == 1) { std::int8_t v; std::memcpy(&v, p, 1); return v; }
      if (t.size == 2) { std::int16_t v; std::memcpy(&v, p, 2); return v; }
      if (t.size == 4) { std::int32_t v; std::memcpy(&v, p, 4); return v; }
      if (t.size == 8) { std::int64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
      break;
    case 'U':
      if (t.size == 1) return p[0];
      if (t.size == 2) { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
      if (t.size == 4) { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
      if (t.size == 8) { std::uint64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
      break;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

template <class T>
void put(unsigned char* p, double v) {
  T t;
  if constexpr (std::is_integral_v<T>) {
    if (!std::isfinite(v)) v = 0;
    v = std::clamp(v, static_cast<double>(std::numeric_limits<T>::lowest()),
                   static_cast<double>(std::numeric_limits<T>::max()));
    t = static_cast<T>(std::llround(v));
  } else {
    t = static_cast<T>(v);
  }
  std::memcpy(p, &t, sizeof(T));
}

void store(unsigned char* p, ScalarType t, double v) {
  switch (t.kind) {
    case 'F': if (t.size == 4) put<float>(p, v); else put<double>(p, v); break;
    case 'I':
      if (t.size == 1) put<std::int8_t>(p, v);
      else if (t.size == 2) put<std::int16_t>(p, v);
      else if (t.size == 4) put<std::int32_t>(p, v);
      else put<std::int64_t>(p, v);
      break;
    default:
      if (t.size == 1) put<std::uint8_t>(p, v);
      else if (t.size == 2) put<std::uint16_t>(p, v);
      else if (t.size == 4) put<std::uint32_t>(p, v);
      else put<std::uint64_t>(p, v);
      break;
  }
}

bool ply_type(const std::string& s, ScalarType* t) {
  static const struct { const char* n; char k; std::uint8_t sz; } map[] = {
      {"char", 'I', 1}, {"int8", 'I', 1}, {"uchar", 'U', 1}, {"uint8", 'U', 1},
      {"short", 'I', 2}, {"int16", 'I', 2}, {"ushort", 'U', 2}, {"uint16", 'U', 2},
      {"int", 'I', 4}, {"int32", 'I', 4}, {"uint", 'U', 4}, {"uint32", 'U', 4},
      {"float", 'F', 4}, {"float32", 'F', 4}, {"double", 'F', 8}, {"float64", 'F', 8}};
  for (const auto& m : map)
    if (s == m.n) {
      *t = ScalarType{m.k, m.sz};
      return true;
    }
  return false;
}

const char* ply_name(ScalarType t) {
  switch (t.kind) {
    case 'F': return t.size == 8 ? "double" : "float";
    case 'I': return t.size == 1 ? "char" : t.size == 2 ? "short" : "int";
    default: return t.size == 1 ? "uchar" : t.size == 2 ? "ushort" : "uint";
  }
}

bool parse_double(const char* b, const char* e, double* v) {
  while (b < e && (*b == ' ' || *b == '\t')) ++b;
  if (b == e) return false;
  // "nan" / "inf" are legal values in PCD ascii.
  auto r = std::from_chars(b, e, *v);
  if (r.ec == std::errc()) return true;
  if (e - b >= 3 && (std::strncmp(b, "nan", 3) == 0 || std::strncmp(b, "NaN", 3) == 0 || std::strncmp(b, "-nan", 4) == 0)) {
    *v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  return false;
}

// Splits a line into whitespace-separated tokens (views into the line).
std::size_t tokenize(char* line, const char** tok, const char** tok_end, std::size_t max) {
  std::size_t n = 0;
  char* p = line;
  while (*p != '\0' && n < max) {
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') ++p;
    if (*p == '\0') break;
    tok[n] = p;
    while (*p != '\0' && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n') ++p;
    tok_end[n] = p;
    ++n;
  }
  return n;
}

class FileReader : public CloudReader {
 public:
  ~FileReader() override {
    if (f_) std::fclose(f_);
  }
  std::uint64_t position() const override { return pos_; }

  std::FILE* f_ = nullptr;
  std::string path_;
  std::uint64_t pos_ = 0;
  std::vector<Slot> slots_;
  std::size_t record_ = 0;  // bytes per point (binary) or tokens per line (ascii)
  std::size_t done_ = 0;    // points delivered
  bool ascii_ = false;
  bool declared_ = true;    // false for XYZ: read to the end
  std::vector<unsigned char> rec_;
  char line_[65536];

  bool getline(std::string* err) {
    if (!std::fgets(line_, sizeof line_, f_)) {
      if (std::ferror(f_) && err) *err = path_ + ": read error: " + std::strerror(errno);
      return false;
    }
    pos_ += std::strlen(line_);
    return true;
  }

  void deliver(const double* xyz, double intensity, Point* p) {
    p->x_mm = static_cast<float>(xyz[0]);
    p->y_mm = static_cast<float>(xyz[1]);
    p->z_mm = static_cast<float>(xyz[2]);
    p->intensity = static_cast<float>(intensity);
    p->tag = 0;
  }

  long read(Point* pts, unsigned char* extras, std::size_t max, std::string* err) override {
    std::size_t n = 0;
    const std::size_t stride = info_.extras_stride;
    if (ascii_) {
      const char* tok[256];
      const char* tend[256];
      while (n < max && (!declared_ || done_ < info_.points)) {
        if (!getline(err)) {
          if (err && !err->empty()) return -1;
          if (declared_) {
            if (err) *err = path_ + ": truncated: the header declares " + std::to_string(info_.points) +
                            " points, the file ends after " + std::to_string(done_);
            return -1;
          }
          break;
        }
        const std::size_t nt = tokenize(line_, tok, tend, 256);
        if (nt == 0 || tok[0][0] == '#') continue;
        if (nt < record_) {
          if (err) *err = path_ + ": point " + std::to_string(done_) + " has " + std::to_string(nt) +
                          " values, " + std::to_string(record_) + " expected";
          return -1;
        }
        double xyz[3] = {0, 0, 0}, inten = 0;
        unsigned char* ex = extras ? extras + n * stride : nullptr;
        for (const Slot& s : slots_) {
          double v;
          if (!parse_double(tok[s.src], tend[s.src], &v)) {
            if (err) *err = path_ + ": point " + std::to_string(done_) + ": '" +
                            std::string(tok[s.src], tend[s.src]) + "' is not a number";
            return -1;
          }
          if (s.target >= 0 && s.target < 3) xyz[s.target] = v;
          else if (s.target == 3 && ex) store(ex + s.dst, s.type, v);
          if (s.intensity) inten = v;
        }
        deliver(xyz, inten, pts + n);
        ++n;
        ++done_;
      }
      return static_cast<long>(n);
    }
    rec_.resize(record_);
    while (n < max && done_ < info_.points) {
      const std::size_t got = std::fread(rec_.data(), 1, record_, f_);
      pos_ += got;
      if (got != record_) {
        if (err) *err = path_ + ": truncated binary data: the header declares " + std::to_string(info_.points) +
                        " points, the file holds " + std::to_string(done_) + (got ? " and a partial one" : "");
        return -1;
      }
      decode_record(rec_.data(), pts + n, extras ? extras + n * stride : nullptr);
      ++n;
      ++done_;
    }
    return static_cast<long>(n);
  }

  void decode_record(const unsigned char* r, Point* p, unsigned char* ex) {
    double xyz[3] = {0, 0, 0}, inten = 0;
    for (const Slot& s : slots_) {
      if (s.target < 0) continue;
      if (s.target < 3) xyz[s.target] = load(r + s.src, s.type);
      else if (ex) std::memcpy(ex + s.dst, r + s.src, s.type.size);
      if (s.intensity) inten = load(r + s.src, s.type);
    }
    deliver(xyz, inten, p);
  }

  // Registers a property; x/y/z become coordinates, other scalars extras.
  void add_property(const std::string& name, ScalarType t, std::size_t src, bool scalar) {
    Slot s;
    s.type = t;
    s.src = src;
    if (!scalar || name == "_") {
      if (name != "_") info_.skipped.push_back(name);
    } else if (name == "x") s.target = 0;
    else if (name == "y") s.target = 1;
    else if (name == "z") s.target = 2;
    else {
      s.target = 3;
      s.dst = info_.extras_stride;
      Property p{name, t, info_.extras_stride};
      info_.extras_stride += t.size;
      if (name == "intensity") {
        info_.intensity_property = static_cast<int>(info_.extras.size());
        s.intensity = true;
      }
      if (name == "profile" || name == "scanline") info_.scan_property = static_cast<int>(info_.extras.size());
      info_.extras.push_back(p);
    }
    slots_.push_back(s);
  }

  bool has_xyz() const {
    bool h[3] = {false, false, false};
    for (const Slot& s : slots_)
      if (s.target >= 0 && s.target < 3) h[s.target] = true;
    return h[0] && h[1] && h[2];
  }
};

// PCD binary_compressed: the whole payload is one LZF block, stored field by field.
class CompressedPcdReader : public FileReader {
 public:
  std::vector<unsigned char> data_;  // decompressed, field-major
  std::vector<std::size_t> field_base_;  // start of each slot's column in data_
  long read(Point* pts, unsigned char* extras, std::size_t max, std::string*) override {
    std::size_t n = 0;
    const std::size_t stride = info_.extras_stride;
    std::vector<unsigned char> r(record_);
    while (n < max && done_ < info_.points) {
      // Gather this point's record from the columns.
      for (std::size_t k = 0; k < slots_.size(); ++k) {
        const Slot& s = slots_[k];
        std::memcpy(r.data() + s.src, data_.data() + field_base_[k] + done_ * s.type.size, s.type.size);
      }
      decode_record(r.data(), pts + n, extras ? extras + n * stride : nullptr);
      ++n;
      ++done_;
    }
    return static_cast<long>(n);
  }
};

// The size of an open regular file; 0 for anything else (a FIFO, a pipe, a device: no size to trust).
std::uint64_t size_of(std::FILE* f) {
  struct stat st {};
  return ::fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) ? static_cast<std::uint64_t>(st.st_size) : 0;
}

bool ends_with(const std::string& s, const char* suf) {
  const std::size_t n = std::strlen(suf);
  if (s.size() < n) return false;
  for (std::size_t i = 0; i < n; ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - n + i])) != suf[i]) return false;
  return true;
}

// What a reader accepts (cloud_io.hpp): points are numbered with 32 bits downstream.
constexpr std::uint64_t kMaxPoints = 0xFFFFFFFFull;
constexpr std::size_t kMaxFields = 256;         // properties / values a point
constexpr std::size_t kMaxRecordBytes = 4096;   // bytes a binary point record
constexpr std::uint64_t kMaxCompressedPayload = std::uint64_t{1} << 30;  // binary_compressed, decompressed whole

// True (with *err set) when a binary body of `points` records of `record` bytes, starting at
// `header_end`, does not fit in a file of `fsize` bytes (0: size unknown, not checked).
bool binary_too_short(const std::string& path, std::size_t points, std::size_t record, std::uint64_t header_end,
                      std::uint64_t fsize, std::string* err) {
  std::uint64_t body = 0, need = 0;
  if (__builtin_mul_overflow(static_cast<std::uint64_t>(record), static_cast<std::uint64_t>(points), &body) ||
      __builtin_add_overflow(header_end, body, &need)) {
    *err = path + ": the header declares " + std::to_string(points) + " points of " + std::to_string(record) +
           " bytes: more than any file holds";
    return true;
  }
  if (fsize == 0 || fsize >= need) return false;
  *err = path + ": truncated binary data: the header declares " + std::to_string(points) + " points (" +
         std::to_string(need - header_end) + " bytes), the file holds " + std::to_string(fsize - header_end) +
         " bytes after the header";
  return true;
}

// True (with *err set) when `points` ascii points of `values` values each cannot fit in the
// `fsize - header_end` bytes after the header (0: size unknown, not checked): a value takes at least
// two bytes, a digit and a separator, so a header cannot claim more points than its file holds.
bool ascii_too_short(const std::string& path, std::size_t points, std::size_t values, std::uint64_t header_end,
                     std::uint64_t fsize, std::string* err) {
  if (fsize == 0 || points == 0) return false;
  const std::uint64_t body = fsize > header_end ? fsize - header_end : 0;
  const std::uint64_t need = 2ull * values * points - 1;  // < 2 x 256 x 2^32: no wrap
  if (body >= need) return false;
  *err = path + ": truncated: the header declares " + std::to_string(points) + " points of " + std::to_string(values) +
         " values (at least " + std::to_string(need) + " bytes of text), the file holds " + std::to_string(body) +
         " bytes after the header";
  return true;
}

// Reads n bytes into *out, growing it with what arrives (a pipe or FIFO has no size to check
// first, so memory follows the bytes read, never the count asked for). False when the file ends
// first (*out holds what came).
bool read_growing(std::FILE* f, std::size_t n, std::vector<unsigned char>* out) {
  out->clear();
  constexpr std::size_t kPiece = std::size_t{1} << 20;
  while (out->size() < n) {
    const std::size_t have = out->size(), piece = std::min(n - have, kPiece);
    if (out->capacity() < have + piece) out->reserve(std::min(n, std::max(have + piece, 2 * have)));
    out->resize(have + piece);
    const std::size_t got = std::fread(out->data() + have, 1, piece, f);
    out->resize(have + got);
    if (got != piece) return false;
  }
  return true;
}

// binary_compressed's size words against the header, the file and LZF's limits (before anything
// is allocated for them).
bool compressed_sizes_ok(const std::string& path, std::uint32_t csize, std::uint32_t usize, std::size_t record,
                         std::size_t points, std::uint64_t pos, std::uint64_t fsize, std::string* err) {
  const std::uint64_t expect = static_cast<std::uint64_t>(record) * points;  // < 2^32 x 2^12: no wrap
  if (usize != expect) {
    *err = path + ": binary_compressed payload would hold " + std::to_string(usize) + " bytes, but " +
           std::to_string(points) + " points of " + std::to_string(record) + " bytes need " + std::to_string(expect);
    return false;
  }
  if (fsize != 0 && pos + 8 + csize > fsize) {
    *err = path + ": truncated binary_compressed data: " + std::to_string(csize) + " compressed bytes declared, " +
           std::to_string(fsize - pos - 8) + " present";
    return false;
  }
  // LZF expands at most 88 times (a 3-byte back reference stands for up to 264 bytes), and a
  // literal run of up to 32 bytes costs one byte more: a payload outside both is refused.
  if (static_cast<std::uint64_t>(usize) > 88ull * csize + 8 ||
      static_cast<std::uint64_t>(csize) > static_cast<std::uint64_t>(usize) + usize / 16 + 16) {
    *err = path + ": binary_compressed data claims " + std::to_string(usize) + " bytes from " + std::to_string(csize) +
           " compressed (LZF expands at most 88 times and grows by at most 1/32)";
    return false;
  }
  if (usize > kMaxCompressedPayload) {
    *err = path + ": a binary_compressed payload of " + std::to_string(usize) + " bytes; it is decompressed whole, " +
           "and at most " + std::to_string(kMaxCompressedPayload) + " bytes are (write the cloud as binary to stream it)";
    return false;
  }
  return true;
}

// What open_ply has read of a PLY header so far.
struct PlyHeader {
  bool in_vertex = false, seen_vertex = false, format_ok = false;
  std::size_t offset = 0, token = 0;  // the vertex record's bytes (binary) or fields (ascii) so far
};

// A header's "format" line, "element" line and vertex "property" line: false with *err on a bad one.
bool ply_format(FileReader* r, const std::string& path, std::istringstream& ls, PlyHeader* h, std::string* err) {
  if (h->format_ok || h->token != 0) {
    *err = path + ": the PLY format line must come once, before the elements";
    return false;
  }
  std::string fmt;
  ls >> fmt;
  if (fmt == "ascii") r->ascii_ = true;
  else if (fmt == "binary_little_endian") r->ascii_ = false;
  else {
    *err = path;
    *err += ": PLY format '" + fmt + "' is not supported (ascii and binary_little_endian are)";
    return false;
  }
  h->format_ok = true;
  return true;
}

bool ply_element(FileReader* r, const std::string& path, std::istringstream& ls, PlyHeader* h, std::string* err) {
  std::string name;
  long long count = -1;
  ls >> name >> count;
  if (name != "vertex") {
    if (!h->seen_vertex) {
      *err = path;
      *err += ": element '" + name + "' comes before the vertex element; vertices must come first";
      return false;
    }
    h->in_vertex = false;
    return true;
  }
  if (h->seen_vertex) {
    *err = path + ": the PLY header has two vertex elements";
    return false;
  }
  if (count < 0 || static_cast<unsigned long long>(count) > kMaxPoints) {
    *err = path + ": the vertex element has no valid count (0.." + std::to_string(kMaxPoints) + ")";
    return false;
  }
  h->in_vertex = true;
  h->seen_vertex = true;
  r->info_.points = static_cast<std::size_t>(count);
  return true;
}

bool ply_property(FileReader* r, const std::string& path, std::istringstream& ls, PlyHeader* h, std::string* err) {
  std::string type, name;
  ls >> type;
  if (type == "list") {
    *err = path + ": list properties in the vertex element are not supported";
    return false;
  }
  ls >> name;
  ScalarType t;
  if (!ply_type(type, &t)) {
    *err = path;
    *err += ": unknown PLY property type '" + type + "'";
    return false;
  }
  r->add_property(name, t, r->ascii_ ? h->token : h->offset, true);
  h->offset += t.size;
  ++h->token;
  if (h->token > kMaxFields) {
    *err = path + ": more than " + std::to_string(kMaxFields) + " vertex properties";
    return false;
  }
  return true;
}

std::unique_ptr<CloudReader> open_ply(const std::string& path, std::FILE* f, std::string* err, std::uint64_t fsize) {
  auto r = std::make_unique<FileReader>();
  r->f_ = f;
  r->path_ = path;
  PlyHeader h;
  for (int guard = 0; guard < 10000; ++guard) {
    if (!r->getline(err)) {
      if (err && err->empty()) *err = path + ": the PLY header has no end_header line";
      return nullptr;
    }
    std::istringstream ls(r->line_);
    std::string kw;
    ls >> kw;
    if (kw == "end_header") break;
    if (kw == "comment") {
      const std::string u = unit_in_comment(r->line_);
      if (!u.empty()) r->info_.units = u;
      continue;
    }
    if (kw == "format" && !ply_format(r.get(), path, ls, &h, err)) return nullptr;
    if (kw == "element" && !ply_element(r.get(), path, ls, &h, err)) return nullptr;
    if (kw == "property" && h.in_vertex && !ply_property(r.get(), path, ls, &h, err)) return nullptr;
  }
  const bool format_ok = h.format_ok, seen_vertex = h.seen_vertex;
  const std::size_t offset = h.offset, token = h.token;
  if (!format_ok || !seen_vertex) {
    *err = path + ": not a valid PLY header (no format line or no vertex element)";
    return nullptr;
  }
  if (!r->has_xyz()) {
    *err = path + ": the vertex element has no x, y and z properties";
    return nullptr;
  }
  r->record_ = r->ascii_ ? token : offset;
  // Every property inside the record (a header the checks above let through must still not send a
  // reader past its record).
  for (const Slot& sl : r->slots_)
    if ((r->ascii_ && sl.src >= r->record_) || (!r->ascii_ && sl.src + sl.type.size > r->record_)) {
      *err = path + ": the PLY header's properties do not fit its records";
      return nullptr;
    }
  r->info_.format = r->ascii_ ? Format::kPlyAscii : Format::kPlyBinary;
  r->info_.width = r->info_.points;
  if (!r->ascii_ && binary_too_short(path, r->info_.points, r->record_, r->pos_, fsize, err)) return nullptr;
  if (r->ascii_ && ascii_too_short(path, r->info_.points, r->record_, r->pos_, fsize, err)) return nullptr;
  return r;
}

// The PCD header's lines, as read (nothing checked yet).
struct PcdHeader {
  std::vector<std::string> names, types;
  std::vector<int> sizes, counts;
  long long width = -1, height = 1, points = -1;
  std::string data;
  std::string units;  // named by a '#' comment line
};

bool read_pcd_header(FileReader* r, PcdHeader* h, std::string* err) {
  for (int guard = 0; guard < 1000; ++guard) {
    if (!r->getline(err)) {
      if (err && err->empty()) *err = r->path_ + ": the PCD header has no DATA line";
      return false;
    }
    std::istringstream ls(r->line_);
    std::string kw;
    ls >> kw;
    if (!kw.empty() && kw[0] == '#') {
      const std::string u = unit_in_comment(r->line_);
      if (!u.empty()) h->units = u;
    }
    if (kw.empty() || kw[0] == '#') continue;
    std::string v;
    if (kw == "FIELDS") while (ls >> v) h->names.push_back(v);
    else if (kw == "SIZE") { int x; while (ls >> x) h->sizes.push_back(x); }
    else if (kw == "TYPE") while (ls >> v) h->types.push_back(v);
    else if (kw == "COUNT") { int x; while (ls >> x) h->counts.push_back(x); }
    else if (kw == "WIDTH") ls >> h->width;
    else if (kw == "HEIGHT") ls >> h->height;
    else if (kw == "POINTS") ls >> h->points;
    else if (kw == "DATA") { ls >> h->data; return true; }
  }
  *err = r->path_ + ": the PCD header has no DATA line in its first 1000 lines";
  return false;
}

// WIDTH, HEIGHT and POINTS agree and stay in range.
bool check_pcd_size(const std::string& path, PcdHeader* h, std::string* err) {
  if (h->counts.empty()) h->counts.assign(h->names.size(), 1);
  if (h->names.empty() || h->sizes.size() != h->names.size() || h->types.size() != h->names.size() ||
      h->counts.size() != h->names.size()) {
    *err = path + ": the PCD header's FIELDS, SIZE, TYPE and COUNT lines do not match";
    return false;
  }
  const auto max = static_cast<long long>(kMaxPoints);
  long long wh = 0;
  if (h->width < 0 || h->height < 1 || h->width > max || h->height > max || __builtin_mul_overflow(h->width, h->height, &wh) ||
      wh > max) {
    *err = path + ": the PCD header has no valid WIDTH/HEIGHT (WIDTH x HEIGHT must be 0.." + std::to_string(kMaxPoints) + ")";
    return false;
  }
  if (h->points < 0) h->points = wh;
  if (h->points != wh) {
    *err = path + ": the PCD header lies about its size: POINTS " + std::to_string(h->points) + " but WIDTH x HEIGHT = " +
           std::to_string(wh);
    return false;
  }
  if (h->names.size() > kMaxFields) {
    *err = path + ": more than " + std::to_string(kMaxFields) + " fields";
    return false;
  }
  return true;
}

// The fields become slots; the binary record's length in *record.
bool pcd_fields(FileReader* r, const PcdHeader& h, std::size_t* record, std::string* err) {
  const std::string& path = r->path_;
  std::size_t offset = 0;
  for (std::size_t i = 0; i < h.names.size(); ++i) {
    // SIZE is checked before it is narrowed: a SIZE of 260 must not pass as 4 (it did).
    if (h.sizes[i] != 1 && h.sizes[i] != 2 && h.sizes[i] != 4 && h.sizes[i] != 8) {
      *err = path + ": field '" + h.names[i] + "' has SIZE " + std::to_string(h.sizes[i]) + " (1, 2, 4 or 8)";
      return false;
    }
    if (h.counts[i] < 1 || h.counts[i] > static_cast<int>(kMaxRecordBytes)) {
      *err = path + ": field '" + h.names[i] + "' has COUNT " + std::to_string(h.counts[i]) + " (1.." +
             std::to_string(kMaxRecordBytes) + ")";
      return false;
    }
    ScalarType t{h.types[i].empty() ? 'F' : h.types[i][0], static_cast<std::uint8_t>(h.sizes[i])};
    const bool ok_type = (t.kind == 'F' && (t.size == 4 || t.size == 8)) ||
                         ((t.kind == 'I' || t.kind == 'U') && (t.size == 1 || t.size == 2 || t.size == 4 || t.size == 8));
    if (!ok_type) {
      *err = path + ": field '" + h.names[i] + "' has an unsupported type " + h.types[i] + std::to_string(h.sizes[i]);
      return false;
    }
    r->add_property(h.names[i], t, h.data == "ascii" ? 0 : offset, h.counts[i] == 1);
    offset += static_cast<std::size_t>(t.size) * static_cast<std::size_t>(h.counts[i]);
    if (offset > kMaxRecordBytes) {
      *err = path + ": a point record of more than " + std::to_string(kMaxRecordBytes) + " bytes";
      return false;
    }
  }
  if (!r->has_xyz()) {
    *err = path + ": the PCD fields have no x, y and z";
    return false;
  }
  *record = offset;
  return true;
}

// DATA ascii: token index of each slot, one token per value, COUNT values per field.
bool pcd_ascii(FileReader* r, const PcdHeader& h, std::uint64_t fsize, std::string* err) {
  std::size_t tok = 0;
  for (std::size_t i = 0; i < h.names.size(); ++i) {
    r->slots_[i].src = tok;
    tok += static_cast<std::size_t>(h.counts[i]);
  }
  if (tok > kMaxFields) {
    *err = r->path_ + ": more than " + std::to_string(kMaxFields) + " values a point";
    return false;
  }
  r->record_ = tok;
  r->ascii_ = true;
  r->info_.format = Format::kPcdAscii;
  return !ascii_too_short(r->path_, r->info_.points, tok, r->pos_, fsize, err);
}

// DATA binary_compressed: the size words, then the LZF block, read and decompressed whole.
std::unique_ptr<CloudReader> pcd_compressed(std::unique_ptr<FileReader> r, const PcdHeader& h, std::uint64_t fsize,
                                            std::string* err) {
  const std::string& path = r->path_;
  auto c = std::make_unique<CompressedPcdReader>();
  c->f_ = r->f_;
  r->f_ = nullptr;
  c->path_ = path;
  c->pos_ = r->pos_;
  c->info_ = r->info_;
  c->slots_ = r->slots_;
  c->record_ = r->record_;
  c->info_.format = Format::kPcdCompressed;
  unsigned char sz[8];
  if (std::fread(sz, 1, 8, c->f_) != 8) {
    *err = path + ": truncated binary_compressed data: no size words after the header";
    return nullptr;
  }
  std::uint32_t csize, usize;
  std::memcpy(&csize, sz, 4);
  std::memcpy(&usize, sz + 4, 4);
  if (!compressed_sizes_ok(path, csize, usize, c->record_, c->info_.points, c->pos_, fsize, err)) return nullptr;
  std::vector<unsigned char> comp;
  if (!read_growing(c->f_, csize, &comp)) {
    *err = path + ": truncated binary_compressed data (" + std::to_string(comp.size()) + " of " + std::to_string(csize) +
           " bytes)";
    return nullptr;
  }
  c->pos_ += 8 + csize;
  c->data_.resize(usize);
  if (usize != 0) {
    const unsigned got = lzf_decompress(comp.data(), csize, c->data_.data(), usize);
    if (got != usize) {
      *err = path + ": binary_compressed data is corrupt (LZF decompressed " + std::to_string(got) + " of " +
             std::to_string(usize) + " bytes)";
      return nullptr;
    }
  }
  // Field-major: field i's column starts at N * (sum of earlier fields' size x count). Only scalar
  // slots are gathered; a COUNT > 1 slot keeps its first element's bytes (skipped anyway).
  std::size_t col = 0;
  for (std::size_t i = 0; i < h.names.size(); ++i) {
    c->field_base_.push_back(col);
    col += static_cast<std::size_t>(h.sizes[i]) * static_cast<std::size_t>(h.counts[i]) * c->info_.points;
  }
  return c;
}

std::unique_ptr<CloudReader> open_pcd(const std::string& path, std::FILE* f, std::string* err,
                                      std::uint64_t fsize) {
  std::unique_ptr<FileReader> r = std::make_unique<FileReader>();
  r->f_ = f;
  r->path_ = path;
  PcdHeader h;
  std::size_t record = 0;
  if (!read_pcd_header(r.get(), &h, err) || !check_pcd_size(path, &h, err) || !pcd_fields(r.get(), h, &record, err))
    return nullptr;
  r->info_.points = static_cast<std::size_t>(h.points);
  r->info_.width = static_cast<std::size_t>(h.width);
  r->info_.height = static_cast<std::size_t>(h.height);
  r->info_.organized = h.height > 1;
  r->info_.units = h.units;
  r->record_ = record;
  if (h.data == "ascii") return pcd_ascii(r.get(), h, fsize, err) ? std::move(r) : nullptr;
  if (h.data == "binary") {
    r->info_.format = Format::kPcdBinary;
    if (binary_too_short(path, r->info_.points, record, r->pos_, fsize, err)) return nullptr;
    return r;
  }
  if (h.data != "binary_compressed") {
    *err = path + ": PCD DATA '" + h.data + "' is not supported (ascii, binary, binary_compressed are)";
    return nullptr;
  }
  return pcd_compressed(std::move(r), h, fsize, err);
}

std::unique_ptr<CloudReader> open_xyz(const std::string& path, std::FILE* f, std::string* err) {
  auto r = std::make_unique<FileReader>();
  r->f_ = f;
  r->path_ = path;
  r->ascii_ = true;
  r->declared_ = false;
  // Peek at the first data line for the number of columns.
  long start = std::ftell(f);
  std::size_t cols = 0;
  for (int guard = 0; guard < 1000 && cols == 0; ++guard) {
    if (!std::fgets(r->line_, sizeof r->line_, f)) break;
    const char* tok[64];
    const char* te[64];
    const std::size_t nt = tokenize(r->line_, tok, te, 64);
    if (nt == 0 || tok[0][0] == '#') continue;
    cols = nt;
  }
  if (cols < 3) {
    *err = path + ": no line with at least three numbers (x y z) found";
    return nullptr;
  }
  std::fseek(f, start, SEEK_SET);
  const char* names[] = {"x", "y", "z"};
  for (std::size_t i = 0; i < cols && i < 64; ++i) {
    std::string name = i < 3 ? names[i] : (i == 3 ? std::string("intensity") : "c" + std::to_string(i));
    r->add_property(name, ScalarType{'F', 4}, i, true);
  }
  r->record_ = std::min<std::size_t>(cols, 64);
  r->info_.format = Format::kXyz;
  return r;
}

}  // namespace

double extra_value(const unsigned char* record, const Property& p) { return load(record + p.offset, p.type); }

std::string unit_in_comment(const std::string& comment) {
  std::string c(comment);
  for (char& ch : c) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  static const std::regex re(R"((^|[^a-z])units?\s*[:=]?\s*(mm|millimet(re|er)s?|m|met(re|er)s?)([^a-z]|$))");
  std::smatch m;
  if (!std::regex_search(c, m, re)) return {};
  const std::string u = m[2].str();
  return u == "mm" || u.rfind("milli", 0) == 0 ? "mm" : "m";
}

std::unique_ptr<CloudReader> CloudReader::open(const std::string& path, std::string* err) {
  std::string dummy;
  if (err == nullptr) err = &dummy;
  err->clear();
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *err = path + ": cannot open: " + std::strerror(errno);
    return nullptr;
  }
  const std::uint64_t fsize = size_of(f);
  char magic[4] = {0, 0, 0, 0};
  const std::size_t got = std::fread(magic, 1, 3, f);
  std::rewind(f);
  std::unique_ptr<CloudReader> r;
  if (got == 3 && std::memcmp(magic, "ply", 3) == 0) {
    r = open_ply(path, f, err, fsize);
  } else if (ends_with(path, ".pcd")) {
    r = open_pcd(path, f, err, fsize);
  } else if (ends_with(path, ".ply")) {
    std::fclose(f);
    *err = path + ": not a PLY file (it does not start with 'ply')";
    return nullptr;
  } else {
    // A PCD header may start with a comment or VERSION; else treat it as XYZ text.
    char head[16] = {};
    const std::size_t h = std::fread(head, 1, 15, f);
    std::rewind(f);
    if (h >= 7 && (std::strncmp(head, "# .PCD", 6) == 0 || std::strncmp(head, "VERSION", 7) == 0))
      r = open_pcd(path, f, err, fsize);
    else
      r = open_xyz(path, f, err);
  }
  if (!r) return nullptr;  // the reader that owned f closed it
  r->file_size_ = fsize;
  return r;
}

// -----------------------------------------------------------------------------------------------

std::unique_ptr<CloudWriter> CloudWriter::create(const std::string& path, const std::vector<Property>& extras,
                                                 std::string* err, bool with_class, const std::string& units) {
  auto w = std::unique_ptr<CloudWriter>(new CloudWriter());
  w->with_class_ = with_class;
  w->path_ = path;
  w->pcd_ = ends_with(path, ".pcd");
  w->xyz_ = ends_with(path, ".xyz");
  struct stat st {};
  const bool special = ::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode);
  if (!special) w->tmp_ = path + ".tmp." + std::to_string(::getpid());
  const std::string& target = special ? path : w->tmp_;
  w->f_ = std::fopen(target.c_str(), "wb");
  if (w->f_ == nullptr) {
    if (err) *err = target + ": cannot create: " + std::strerror(errno);
    return nullptr;
  }
  w->extras_ = extras;
  for (const Property& p : extras) w->stride_ += p.type.size;
  // Counts are written as fixed-width fields and patched at close.
  if (w->xyz_) {
    // Text, "x y z" a line, no header: the coordinates only.
  } else if (w->pcd_) {
    std::string fields = "x y z", size = "4 4 4", type = "F F F", count = "1 1 1";
    if (with_class) {
      fields += " class";
      size += " 1";
      type += " U";
      count += " 1";
    }
    for (const Property& p : extras) {
      fields += " " + p.name;
      size += " " + std::to_string(p.type.size);
      type += std::string(" ") + p.type.kind;
      count += " 1";
    }
    std::fprintf(w->f_, "# .PCD v0.7 - Point Cloud Data file format (written by seamstream)\n");
    if (!units.empty()) std::fprintf(w->f_, "# units %s\n", units.c_str());
    std::fprintf(w->f_, "VERSION 0.7\n");
    std::fprintf(w->f_, "FIELDS %s\nSIZE %s\nTYPE %s\nCOUNT %s\n", fields.c_str(), size.c_str(), type.c_str(), count.c_str());
    std::fprintf(w->f_, "WIDTH ");
    w->width_pos_ = std::ftell(w->f_);
    std::fprintf(w->f_, "%012d\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS ", 0);
    w->count_pos_ = std::ftell(w->f_);
    std::fprintf(w->f_, "%012d\nDATA binary\n", 0);
  } else {
    std::fprintf(w->f_, "ply\nformat binary_little_endian 1.0\ncomment written by seamstream\n");
    if (!units.empty()) std::fprintf(w->f_, "comment units %s\n", units.c_str());
    std::fprintf(w->f_, "element vertex ");
    w->count_pos_ = std::ftell(w->f_);
    std::fprintf(w->f_, "%012d\nproperty float x\nproperty float y\nproperty float z\n", 0);
    if (with_class) std::fprintf(w->f_, "property uchar class\n");
    for (const Property& p : extras) std::fprintf(w->f_, "property %s %s\n", ply_name(p.type), p.name.c_str());
    std::fprintf(w->f_, "end_header\n");
  }
  return w;
}

CloudWriter::~CloudWriter() {
  if (f_) std::fclose(f_);
  if (f_ && !tmp_.empty()) ::unlink(tmp_.c_str());
}

bool CloudWriter::write(const Point* pts, const std::uint8_t* cls, const unsigned char* extras, std::size_t n,
                        std::string* err) {
  if (xyz_) {
    bool ok = true;
    for (std::size_t i = 0; i < n && ok; ++i)  // %.9g: a float's every digit, so it reads back bit for bit
      ok = std::fprintf(f_, "%.9g %.9g %.9g\n", static_cast<double>(pts[i].x_mm), static_cast<double>(pts[i].y_mm),
                        static_cast<double>(pts[i].z_mm)) > 0;
    if (!ok) {
      if (err) *err = path_ + ": write failed: " + std::strerror(errno);
      return false;
    }
    count_ += n;
    return true;
  }
  if (n == 0) return true;  // nothing to write (and no buffer to hand fwrite)
  const std::size_t head = with_class_ ? 13 : 12;
  const std::size_t rec = head + stride_;
  buf_.resize(rec * n);
  unsigned char* o = buf_.data();
  for (std::size_t i = 0; i < n; ++i) {
    std::memcpy(o, &pts[i].x_mm, 4);
    std::memcpy(o + 4, &pts[i].y_mm, 4);
    std::memcpy(o + 8, &pts[i].z_mm, 4);
    if (with_class_) o[12] = cls ? cls[i] : 0;
    if (stride_ && extras) std::memcpy(o + head, extras + i * stride_, stride_);
    else if (stride_) std::memset(o + head, 0, stride_);
    o += rec;
  }
  if (std::fwrite(buf_.data(), 1, buf_.size(), f_) != buf_.size()) {
    if (err) *err = path_ + ": write failed: " + std::strerror(errno);
    return false;
  }
  count_ += n;
  return true;
}

bool CloudWriter::close(std::string* err) {
  if (!f_) return true;
  char num[16];
  std::snprintf(num, sizeof num, "%012llu", static_cast<unsigned long long>(count_));
  bool ok = xyz_ || (std::fseek(f_, count_pos_, SEEK_SET) == 0 && std::fwrite(num, 1, 12, f_) == 12);
  if (pcd_) ok = ok && std::fseek(f_, width_pos_, SEEK_SET) == 0 && std::fwrite(num, 1, 12, f_) == 12;
  ok = std::fflush(f_) == 0 && ok;
  ok = (!tmp_.empty() ? ::fsync(fileno(f_)) == 0 : true) && ok;
  const std::string why = ok ? std::string() : std::strerror(errno);
  ok = (std::fclose(f_) == 0) && ok;
  f_ = nullptr;
  if (ok && !tmp_.empty() && ::rename(tmp_.c_str(), path_.c_str()) != 0) {
    if (err) *err = path_ + ": cannot move the finished file into place: " + std::strerror(errno);
    ::unlink(tmp_.c_str());
    return false;
  }
  if (!ok) {
    if (err) *err = path_ + ": could not finish the file: " + (why.empty() ? std::strerror(errno) : why.c_str());
    if (!tmp_.empty()) ::unlink(tmp_.c_str());
  }
  return ok;
}

}  // namespace seamstream::io
