// libFuzzer target: the cloud readers (PLY ascii/binary, PCD ascii/binary/binary_compressed, XYZ).
// The first byte of the input picks the file name's extension (.ply, .pcd, .xyz: the readers look
// at it), the rest is the file. Every point is read; the target checks that a reader never
// claims more points than it delivers on success and never over-reads (ASan).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "seamstream/drivers/cloud_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const char* kExt[3] = {".ply", ".pcd", ".xyz"};
  static const std::string base = "/dev/shm/seamstream_fuzz_cloud_" + std::to_string(::getpid());
  const std::string path = base + kExt[data[0] % 3];
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return 0;
  std::fwrite(data + 1, 1, size - 1, f);
  std::fclose(f);
  std::string err;
  auto r = seamstream::io::CloudReader::open(path, &err);
  if (r) {
    const std::size_t stride = r->info().extras_stride;
    std::vector<seamstream::Point> pts(512);
    std::vector<unsigned char> ex(512 * (stride ? stride : 1));
    std::uint64_t got = 0;
    for (;;) {
      const long n = r->read(pts.data(), stride ? ex.data() : nullptr, pts.size(), &err);
      if (n <= 0) {
        if (n == 0 && r->info().points != 0 && got != r->info().points && r->info().format != seamstream::io::Format::kXyz)
          __builtin_trap();  // a clean end must deliver what the header declared
        break;
      }
      got += static_cast<std::uint64_t>(n);
      if (got > (std::uint64_t{1} << 24)) break;
    }
  }
  std::remove(path.c_str());
  return 0;
}
