// Writes seed corpora for the fuzz targets.
//   make_corpus CAPTURE.pcap OUTDIR   fuzz_ingest: each seed holds the datagrams of one profile in
//                                     the fuzzer's length-prefixed framing
//   make_corpus --frames OUTDIR       fuzz_frame: frames the encoder writes for a few small cells
//                                     (the first byte picks the plain or the authenticating receiver)
#include <cstdio>
#include <string>
#include <vector>

#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/proto/frame.hpp"

namespace {
int frames(const std::string& dir) {
  namespace fr = seamstream::proto::frame;
  struct Out {
    std::string dir;
    int files = 0;
  } out{dir};
  fr::EncoderConfig ec;
  ec.max_frame_bytes = 300;
  fr::Encoder enc;
  if (!enc.init(ec, [](void* c, const std::uint8_t* d, std::size_t n) {
        auto* o = static_cast<Out*>(c);
        const std::string path = o->dir + "/frame" + std::to_string(o->files);
        std::FILE* f = std::fopen(path.c_str(), "wb");
        if (!f) return;
        const std::uint8_t mode = static_cast<std::uint8_t>(o->files++ & 1);
        std::fwrite(&mode, 1, 1, f);
        std::fwrite(d, 1, n, f);
        std::fclose(f);
      }, &out))
    return 1;
  for (int c = 0; c < 12; ++c) {
    seamstream::Point p[8];
    for (int i = 0; i < 8; ++i)
      p[i] = {static_cast<float>(c) * 1.7f + 0.2f * static_cast<float>(i), -3.0f + 0.1f * static_cast<float>(i * c), 0.5f, 0, 0};
    enc.add_cell(p, 8, c % 3 ? seamstream::PointClass::kFlat : seamstream::PointClass::kSteep, 1000u * static_cast<unsigned>(c), 0);
  }
  enc.flush();
  return out.files > 0 ? 0 : 1;
}
}  // namespace

int main(int argc, char** argv) {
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
