#pragma once
/// The Tello's video as H.264 over UDP, both ends: an encoder (the emulator's camera), the
/// datagrams (at most 1460 bytes; a shorter one ends an access unit), their reassembly, and a
/// decoder that says which pictures to trust. FFmpeg's libavcodec (libx264 to encode, its own
/// h264 decoder), libswscale for the colour conversion.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"

namespace hybridmap::drone {

struct H264EncoderOptions {
  int width = 960;
  int height = 720;
  double fps = 30;
  /// A key frame (IDR, with its SPS and PPS) every this many frames.
  int keyframe_interval = 30;
  /// Average bit rate (bits/s); the Tello streams some 2-4 Mbit/s.
  int bit_rate = 3'000'000;
  Status Validate() const;
};

/// Encodes RGB pictures to Annex-B access units, one per picture, with no delay (x264's
/// ultrafast preset and zero-latency tuning: no B-frames, no look-ahead).
class H264Encoder {
 public:
  static StatusOr<std::unique_ptr<H264Encoder>> Create(const H264EncoderOptions& options);
  ~H264Encoder();
  /// The access unit of `picture` (its size must be the options'); `keyframe` says whether it is
  /// an IDR frame; `force_keyframe` makes it one.
  StatusOr<std::vector<std::uint8_t>> Encode(const ColorImage& picture, bool* keyframe = nullptr,
                                             bool force_keyframe = false);

 private:
  H264Encoder() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Splits an access unit into datagrams of `max_size` bytes, the last one shorter: when the
/// unit's length is a multiple of `max_size`, a datagram of one zero byte follows (Annex B's
/// trailing_zero_8bits; a datagram of exactly `max_size` would not end the unit).
std::vector<std::vector<std::uint8_t>> PacketizeAccessUnit(std::span<const std::uint8_t> unit,
                                                           size_t max_size = 1460);

/// Joins datagrams into access units: bytes are appended until a datagram shorter than
/// `max_size` ends the unit. A unit that grows past `max_unit_bytes` (a stream without short
/// datagrams, garbage) is dropped and counted.
class AccessUnitAssembler {
 public:
  explicit AccessUnitAssembler(size_t max_size = 1460, size_t max_unit_bytes = 4 << 20)
      : max_size_(max_size), max_unit_bytes_(max_unit_bytes) {}
  /// The completed unit when `datagram` ends one.
  std::optional<std::vector<std::uint8_t>> Add(std::span<const std::uint8_t> datagram);
  int dropped_units() const { return dropped_units_; }

 private:
  size_t max_size_, max_unit_bytes_;
  std::vector<std::uint8_t> unit_;
  bool overflow_ = false;
  int dropped_units_ = 0;
};

/// The emulator's capture stamp: an H.264 SEI message (user data unregistered, with the
/// project's UUID) before the picture's slices, carrying the time it was rendered (system clock
/// seconds) and its frame number, so that a client can score its poses against the emulator's
/// truth and measure the latency from capture. Decoders ignore it; a real Tello sends none.
struct CaptureStamp {
  double time_s = 0;
  int index = 0;
};
/// The SEI NAL unit (with its start code) to put before an access unit.
std::vector<std::uint8_t> CaptureStampNal(const CaptureStamp& stamp);
/// The stamp in the first NAL units of `unit`, if it carries one.
std::optional<CaptureStamp> FindCaptureStamp(std::span<const std::uint8_t> unit);

struct DecodedPicture {
  ColorImage rgb;
  bool keyframe = false;
  /// The picture may show corruption: its unit failed to decode cleanly, or it refers to one
  /// that did (every picture after a damaged one until the next clean key frame).
  bool damaged = false;
};

/// Decodes access units (Annex-B) to RGB. Damaged or undecodable data is never an error, only
/// counted and reported in `damaged`: a lossy link must not stop the video.
class H264Decoder {
 public:
  static StatusOr<std::unique_ptr<H264Decoder>> Create();
  ~H264Decoder();
  /// The picture of `unit`, or nothing when it gives none (no key frame yet, parameter sets
  /// alone, undecodable). Fails only when the decoder itself cannot run.
  StatusOr<std::optional<DecodedPicture>> Decode(std::span<const std::uint8_t> unit);
  int errors() const { return errors_; }
  int decoded() const { return decoded_; }

 private:
  H264Decoder() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool damaged_until_key_ = true;  // nothing is trusted before the first key frame
  int slices_per_picture_ = 0;     // the most slices a clean key frame had
  int errors_ = 0, decoded_ = 0;
};

}  // namespace hybridmap::drone
