// libFuzzer target: arbitrary bytes as the original system's mapping conversation (a 64-byte
// calibration, then 32-byte headers each followed by a frame message).

#include <cstddef>
#include <cstdint>
#include <span>

#include "hybridmap/net/legacy_protocol.h"

namespace legacy = hybridmap::net::legacy;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hybridmap::net::ProtocolLimits limits;
  limits.max_message_bytes = 1 << 20;
  limits.max_image_side_px = 512;
  const std::span<const std::uint8_t> bytes(data, size);
  if (size < legacy::kCalibrationBytes) {
    (void)legacy::DecodeAck(bytes);
    return 0;
  }
  auto calibration = legacy::DecodeCalibration(bytes.first(legacy::kCalibrationBytes), limits);
  if (!calibration.ok()) return 0;
  size_t offset = legacy::kCalibrationBytes;
  const bool compressed = (size & 1) == 0;
  while (size - offset >= legacy::kFrameHeaderBytes) {
    auto header = legacy::DecodeFrameHeader(bytes.subspan(offset, legacy::kFrameHeaderBytes),
                                            *calibration, compressed, limits);
    offset += legacy::kFrameHeaderBytes;
    if (!header.ok()) return 0;
    const size_t n = std::min(header->FrameBytes(), size - offset);
    (void)legacy::DecodeFrame(bytes.subspan(offset, n), *header, compressed);
    offset += n;
  }
  return 0;
}
