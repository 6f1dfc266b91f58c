// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), as used by iSCSI, ext4 and SCTP.
// Slice-by-8 tables everywhere; on x86-64 CPUs with SSE4.2 its CRC32 instruction instead (chosen at the
// first call, the same values). No allocation, no global state beyond a constant table and that choice.
#pragma once

#include <cstddef>
#include <cstdint>

namespace seamstream {

/// CRC-32C of [data, data + len), continuing from `crc` (0 to start). crc32c("123456789") = 0xE3069283.
std::uint32_t crc32c(const void* data, std::size_t len, std::uint32_t crc = 0) noexcept;

/// The table-driven code alone, whatever the CPU: the reference the instruction's path is tested against.
std::uint32_t crc32c_tables(const void* data, std::size_t len, std::uint32_t crc = 0) noexcept;

}  // namespace seamstream
