// libFuzzer target: arbitrary bytes into the native protocol's framer and every payload decoder.
// Nothing may crash, hang, leak or read out of bounds (built with ASan and UBSan).

#include <cstddef>
#include <cstdint>
#include <span>

#include "hybridmap/net/native_protocol.h"

namespace native = hybridmap::net::native;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  hybridmap::net::ProtocolLimits limits;
  limits.max_message_bytes = 1 << 16;
  limits.max_string_bytes = 256;
  limits.max_image_side_px = 4096;
  const std::span<const std::uint8_t> bytes(data, size);
  // Payload decoders straight on the input.
  (void)native::DecodeHello(bytes, limits);
  (void)native::DecodeHelloAck(bytes);
  (void)native::DecodeFrame(bytes, limits);
  (void)native::DecodeFrameAck(bytes);
  (void)native::DecodeEndAck(bytes);
  (void)native::DecodeError(bytes, limits);
  (void)native::DecodeSubscribe(bytes);
  (void)native::DecodeMapUpdate(bytes, limits);
  (void)native::DecodeText(bytes, limits.max_string_bytes);
  // The stream, fed in uneven pieces, each message decoded by its type.
  native::MessageFramer framer(limits);
  size_t offset = 0, piece = 1;
  while (offset < size) {
    const size_t n = std::min(piece, size - offset);
    framer.Feed(bytes.subspan(offset, n));
    offset += n;
    piece = piece * 3 % 17 + 1;
    for (;;) {
      auto next = framer.Next();
      if (!next.ok() || !next->has_value()) break;
      const native::Message& m = **next;
      switch (m.type) {
        case native::MessageType::kHello:
          (void)native::DecodeHello(m.payload, limits);
          break;
        case native::MessageType::kFrame:
          (void)native::DecodeFrame(m.payload, limits);
          break;
        default:
          (void)native::DecodeText(m.payload, limits.max_string_bytes);
          break;
      }
    }
  }
  return 0;
}
