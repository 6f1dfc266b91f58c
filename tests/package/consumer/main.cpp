// Installed-package consumer, C++: the core on a few synthetic scanlines.
#include <cstdio>
#include <memory>
#include <vector>

#include "seamstream/simplifier.hpp"

int main() {
  seamstream::Config cfg;
  cfg.cell_mm = 2.0f;
  seamstream::Budget bud;
  const std::size_t need = seamstream::Simplifier::required_bytes(cfg, bud);
  std::unique_ptr<unsigned char[]> raw(new unsigned char[need + 16]);
  void* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.get()) + 15) / 16 * 16);
  std::size_t kept = 0;
  seamstream::Status st;
  auto* s = seamstream::Simplifier::create(cfg, bud, arena, need,
                                           [](void* c, const seamstream::Point*, std::size_t n, const seamstream::CellInfo&) {
                                             *static_cast<std::size_t*>(c) += n;
                                           },
                                           &kept, &st);
  if (!s) return 1;
  std::vector<seamstream::Point> line(200);
  for (int k = 0; k < 100; ++k) {
    for (int i = 0; i < 200; ++i) line[static_cast<std::size_t>(i)] = {0.25f * static_cast<float>(k), 0.1f * static_cast<float>(i), 0, 0, 0};
    (void)s->push({{}, line.data(), line.size()});
  }
  (void)s->flush();
  std::printf("cpp %llu %zu %d\n", static_cast<unsigned long long>(s->stats().points_in), kept, s->stats().balanced() ? 1 : 0);
  return s->stats().balanced() && kept > 0 ? 0 : 2;
}
