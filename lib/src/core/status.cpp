// Names of the core's status codes.
#include "seamstream/core/types.hpp"

namespace seamstream {

const char* status_name(Status s) noexcept {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kBadArgument: return "bad argument";
    case Status::kBufferTooSmall: return "buffer too small";
    case Status::kMisaligned: return "misaligned buffer";
    case Status::kBadState: return "bad state";
    case Status::kOutputFull: return "output queue full";
    case Status::kEmpty: return "empty";
  }
  return "unknown";
}

}  // namespace seamstream
