// libFuzzer target: arbitrary bytes into the remote detector's answer decoders (the binary
// Detections payload and the detections JSON). Nothing may crash, hang, leak or read out of
// bounds (built with ASan and UBSan).

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "hybridmap/net/detector_protocol.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hybridmap::net::ProtocolLimits limits;
  limits.max_message_bytes = 1 << 16;
  const std::span<const std::uint8_t> bytes(data, size);
  (void)hybridmap::net::DecodeDetections(bytes, limits);
  (void)hybridmap::net::ParseDetectionsJson(std::string(bytes.begin(), bytes.end()));
  return 0;
}
