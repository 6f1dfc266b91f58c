// Writes the seed corpus for fuzz_ingest from a capture: each seed holds the datagrams of one
// profile in the fuzzer's length-prefixed framing.   make_corpus CAPTURE.pcap OUTDIR
#include <cstdio>
#include <string>
#include <vector>

#include "seamstream/drivers/pcap_io.hpp"

int main(int argc, char** argv) {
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
