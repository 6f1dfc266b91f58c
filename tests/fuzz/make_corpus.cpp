// Writes seed corpora for the fuzz targets.
//   make_corpus CAPTURE.pcap OUTDIR   fuzz_ingest: each seed holds the datagrams of one profile in
//                                     the fuzzer's length-prefixed framing
//   make_corpus --frames OUTDIR       fuzz_frame: frames the encoder writes for a few small cells (varint
//                                     and packed cloud frames, seam frames, a heartbeat)
//                                     (the first byte picks the plain or the authenticating receiver)
//   make_corpus --clouds OUTDIR       fuzz_cloud: small files of every format the readers take (the
//                                     first byte picks the extension: 0 .ply, 1 .pcd, 2 .xyz)
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <lzf.h>

#include <cstring>

#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/proto/out/frame.hpp"

namespace {
int frames(const std::string& dir) {
  namespace fr = seamstream::proto::frame;
  struct Out {
    std::string dir;
    int files = 0;
  } out{dir};
  auto write = [](void* c, const std::uint8_t* d, std::size_t n) {
    auto* o = static_cast<Out*>(c);
    const std::string path = o->dir + "/frame" + std::to_string(o->files);
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return;
    const std::uint8_t mode = static_cast<std::uint8_t>(o->files++ & 1);
    std::fwrite(&mode, 1, 1, f);
    std::fwrite(d, 1, n, f);
    std::fclose(f);
  };
  // Cloud frames in both codings: cells of a few points, and scanlines (points of one travel
  // coordinate along a bent profile) as the packed coder sees them from a scan.
  for (fr::Coding coding : {fr::Coding::kVarint, fr::Coding::kPacked}) {
    fr::EncoderConfig ec;
    ec.max_frame_bytes = 300;
    ec.coding = coding;
    fr::Encoder enc;
    if (!enc.init(ec, write, &out)) return 1;
    for (int c = 0; c < 12; ++c) {
      seamstream::Point p[8];
      for (int i = 0; i < 8; ++i)
        p[i] = {static_cast<float>(c) * 1.7f + 0.2f * static_cast<float>(i), -3.0f + 0.1f * static_cast<float>(i * c), 0.5f, 0, 0};
      enc.add_cell(p, 8, c % 3 ? seamstream::PointClass::kFlat : seamstream::PointClass::kSteep, 1000u * static_cast<unsigned>(c), 0);
    }
    for (int line = 0; line < 6; ++line) {
      seamstream::Point p[16];
      for (int i = 0; i < 16; ++i) {
        const float u = 0.4f * static_cast<float>(i);
        p[i] = {0.25f * static_cast<float>(line), u < 3.0f ? u : 3.0f, u < 3.0f ? 0.01f * static_cast<float>(i % 3) : u - 3.0f, 0, 0};
      }
      enc.add_cell(p, 16, line % 2 ? seamstream::PointClass::kFlat : seamstream::PointClass::kSteep, 5000u, 0);
    }
    enc.flush();
  }
  fr::EncoderConfig ec;
  ec.max_frame_bytes = 300;
  fr::Encoder enc;
  if (!enc.init(ec, write, &out)) return 1;
  // Seam frames (with and without geometry) and a heartbeat: seeds for the seam decoder.
  for (int k = 0; k < 6; ++k) {
    seamstream::seam::SeamVertex v;
    v.side = static_cast<std::int8_t>(k & 1 ? 1 : -1);
    v.events = static_cast<std::uint8_t>(k == 0 ? seamstream::seam::kSeamStart : k == 5 ? seamstream::seam::kSeamLost : 0);
    v.joints = static_cast<std::uint16_t>(k == 5 ? 0 : 12);
    v.travel_mm = k;
    v.timestamp_ns = 1000000u * static_cast<unsigned>(k);
    v.root[0] = static_cast<float>(k);
    v.root[1] = 5.0f * v.side;
    v.toe_flange[1] = 11.0f * v.side;
    v.toe_web[2] = 6.0f;
    v.dir[1] = 0.7f * v.side;
    v.dir[2] = 0.7f;
    v.tangent[0] = 1.0f;
    v.leg_flange_mm = v.leg_web_mm = 6.0f;
    v.root_gap_mm = k == 3 ? 1.2f : std::nanf("");
    v.quality = 0.9f;
    enc.add_seam(v);
    if (k % 2 == 1) enc.flush_seam();
  }
  enc.flush_seam();
  enc.heartbeat(42, 1.0);
  return out.files > 0 ? 0 : 1;
}
}  // namespace

void seed(const std::string& dir, int n, std::uint8_t ext, const std::string& body) {
  std::FILE* f = std::fopen((dir + "/cloud" + std::to_string(n)).c_str(), "wb");
  if (!f) return;
  std::fwrite(&ext, 1, 1, f);
  std::fwrite(body.data(), 1, body.size(), f);
  std::fclose(f);
}

std::string slurp(const std::string& p) {
  std::string s;
  if (std::FILE* f = std::fopen(p.c_str(), "rb")) {
    char b[4096];
    for (std::size_t k; (k = std::fread(b, 1, sizeof b, f)) > 0;) s.append(b, k);
    std::fclose(f);
  }
  return s;
}

int clouds(const std::string& dir) {
  namespace io = seamstream::io;
  int n = 0;
  seed(dir, n++, 0, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                     "property uchar label\nend_header\n1 2 3 1\n4 5 6 2\n7 8 9 3\n");
  seed(dir, n++, 1, "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 2\n"
                     "POINTS 4\nDATA ascii\n1 2 3 0.5\nnan nan nan 0\n4 5 6 1\n7 8 9 2\n");
  seed(dir, n++, 2, "1 2 3\n4 5 6 7\n# a comment\n8 9 10\n");
  // Binary PLY and PCD as the writer makes them, with a profile property.
  const std::vector<io::Property> props = {{"intensity", {'F', 4}, 0}, {"profile", {'U', 4}, 4}};
  for (const char* ext : {".ply", ".pcd"}) {
    const std::string p = dir + "/tmp_cloud" + ext;
    std::string err;
    auto w = io::CloudWriter::create(p, props, &err);
    if (!w) return 1;
    seamstream::Point pts[6];
    unsigned char ex[6 * 8];
    for (std::uint32_t i = 0; i < 6; ++i) {
      pts[i] = {static_cast<float>(i), 0.5f * static_cast<float>(i), 1.0f, 0.25f, 0};
      const float in = 0.25f;
      const std::uint32_t prof = i / 3;
      std::memcpy(ex + i * 8, &in, 4);
      std::memcpy(ex + i * 8 + 4, &prof, 4);
    }
    if (!w->write(pts, nullptr, ex, 6, &err) || !w->close(&err)) return 1;
    seed(dir, n++, ext[2] == 'l' ? 0 : 1, slurp(p));
    std::remove(p.c_str());
  }
  // binary_compressed: columns x, y, z of four points, LZF-compressed.
  float cols[12];
  for (int i = 0; i < 12; ++i) cols[i] = static_cast<float>(i % 4) * 0.5f + static_cast<float>(i / 4);
  unsigned char comp[256];
  const unsigned csize = lzf_compress(cols, sizeof cols, comp, sizeof comp);
  if (csize == 0) return 1;
  std::string pcd = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4\nHEIGHT 1\nPOINTS 4\n"
                    "DATA binary_compressed\n";
  const std::uint32_t sizes[2] = {csize, static_cast<std::uint32_t>(sizeof cols)};
  pcd.append(reinterpret_cast<const char*>(sizes), 8);
  pcd.append(reinterpret_cast<const char*>(comp), csize);
  seed(dir, n++, 1, pcd);
  return 0;
}

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--clouds") return clouds(argv[2]);
  if (argc == 3 && std::string(argv[1]) == "--frames") return frames(argv[2]);
  if (argc != 3) return 2;
  std::string err;
  auto rd = seamstream::drivers::PcapReader::open(argv[1], &err);
  if (!rd) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  seamstream::drivers::Datagram d;
  std::vector<std::uint8_t> seed = {0};
  int n = 0, files = 0;
  while (rd->next(&d, &err)) {
    seed.push_back(static_cast<std::uint8_t>(d.len));
    seed.push_back(static_cast<std::uint8_t>(d.len >> 8));
    seed.insert(seed.end(), d.data, d.data + d.len);
    if (++n % 4 == 0) {
      const std::string path = std::string(argv[2]) + "/seed" + std::to_string(files++);
      std::FILE* f = std::fopen(path.c_str(), "wb");
      if (!f) return 1;
      std::fwrite(seed.data(), 1, seed.size(), f);
      std::fclose(f);
      seed.assign(1, static_cast<std::uint8_t>(files));
      if (files >= 8) break;
    }
  }
  return 0;
}
