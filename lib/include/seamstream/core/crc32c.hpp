// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), as used by iSCSI, ext4 and SCTP.
// Table-driven, slice-by-8; no allocation, no global state beyond a constant table.
#pragma once

#include <cstddef>
#include <cstdint>

namespace seamstream {

/// CRC-32C of [data, data + len), continuing from `crc` (0 to start). crc32c("123456789") = 0xE3069283.
std::uint32_t crc32c(const void* data, std::size_t len, std::uint32_t crc = 0) noexcept;

}  // namespace seamstream
