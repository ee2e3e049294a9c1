#include "hybridmap/net/legacy_protocol.h"

#include <gtest/gtest.h>

#include <cstring>

#include "hybridmap/net/byte_io.h"

namespace hybridmap::net {
namespace {

const PinholeCamera kCam{64, 48, 50.0, 51.0, 31.5, 23.5};

template <typename T>
void Append(std::vector<std::uint8_t>* out, T v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  out->insert(out->end(), p, p + sizeof(T));
}

// Bytes exactly as the original system's client writes them (struct "<6i8f2i" etc.), built by
// hand from the documented layout, not by our encoder.
std::vector<std::uint8_t> OriginalCalibrationBytes() {
  std::vector<std::uint8_t> b;
  for (std::int32_t v : {48, 64, 3, 48, 64, 1}) Append(&b, v);
  for (float v : {50.0f, 51.0f, 31.5f, 23.5f, 50.0f, 51.0f, 31.5f, 23.5f}) Append(&b, v);
  for (std::int32_t v : {1, 2}) Append(&b, v);
  return b;
}

Frame TestFrame() {
  Frame f;
  f.index = 17;
  f.timestamp_s = 1234.5;
  f.color = ColorImage(64, 48);
  for (int y = 0; y < 48; ++y) {
    for (int x = 0; x < 64; ++x)
      f.color(x, y) = {static_cast<uint8_t>(4 * x), static_cast<uint8_t>(5 * y), 90};
  }
  f.color_camera = kCam;
  f.depth = DepthImage(64, 48, 1.25f);
  f.depth_camera = kCam;
  f.world_from_camera =
      Rigid3d(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix(),
              Eigen::Vector3d(0.5, -1.0, 1.5));
  return f;
}

TEST(LegacyProtocolTest, DecodesTheOriginalCalibrationLayout) {
  const auto bytes = OriginalCalibrationBytes();
  ASSERT_EQ(bytes.size(), legacy::kCalibrationBytes);
  auto c = legacy::DecodeCalibration(bytes, ProtocolLimits());
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->color_camera, kCam);
  ASSERT_TRUE(c->depth_camera.has_value());
  EXPECT_EQ(*c->depth_camera, kCam);
  EXPECT_EQ(legacy::EncodeCalibration(*c), bytes) << "our encoder writes the same bytes";
}

TEST(LegacyProtocolTest, RejectsBadCalibrations) {
  const ProtocolLimits limits;
  auto bytes = OriginalCalibrationBytes();
  EXPECT_FALSE(legacy::DecodeCalibration(std::span(bytes).first(63), limits).ok());
  auto bad = bytes;
  bad[8] = 4;  // colour channels
  EXPECT_NE(legacy::DecodeCalibration(bad, limits).status().message().find("channels"),
            std::string::npos);
  bad = bytes;
  const std::int32_t huge = 100000;
  std::memcpy(bad.data(), &huge, 4);
  EXPECT_FALSE(legacy::DecodeCalibration(bad, limits).ok());
  bad = bytes;
  bad[56] = 2;  // element size of colour
  EXPECT_NE(legacy::DecodeCalibration(bad, limits).status().message().find("element sizes"),
            std::string::npos);
  bad = bytes;
  const float negative = -5.0f;
  std::memcpy(bad.data() + 24, &negative, 4);  // fx0
  EXPECT_NE(legacy::DecodeCalibration(bad, limits).status().message().find("fx"),
            std::string::npos);
}

TEST(LegacyProtocolTest, FrameRoundTripsThroughTheOriginalLayout) {
  const SessionCalibration calibration =
      *legacy::DecodeCalibration(OriginalCalibrationBytes(), ProtocolLimits());
  const Frame frame = TestFrame();
  auto wire = EncodeWireFrame(frame);
  ASSERT_TRUE(wire.ok());
  std::vector<std::uint8_t> header_bytes;
  auto message = legacy::EncodeFrame(*wire, calibration, &header_bytes);
  ASSERT_TRUE(message.ok());
  ASSERT_EQ(header_bytes.size(), legacy::kFrameHeaderBytes);
  // Layout: index at 0, timestamp at 4 (unaligned), two float32 poses from 12, images at 140.
  std::int32_t index;
  double timestamp;
  float t_x;
  std::memcpy(&index, message->data(), 4);
  std::memcpy(&timestamp, message->data() + 4, 8);
  std::memcpy(&t_x, message->data() + 12 + 3 * 4, 4);  // row 0, column 3
  EXPECT_EQ(index, 17);
  EXPECT_EQ(timestamp, 1234.5);
  EXPECT_FLOAT_EQ(t_x, 0.5f);
  EXPECT_EQ(message->size(), 140 + wire->color_bytes.size() + wire->depth_bytes.size());

  auto header =
      legacy::DecodeFrameHeader(header_bytes, calibration, /*compressed=*/true, ProtocolLimits());
  ASSERT_TRUE(header.ok()) << header.status().ToString();
  auto back = legacy::DecodeFrame(*message, *header, true);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  auto decoded = DecodeWireFrame(*back, calibration);
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ(decoded->index, 17);
  EXPECT_LT((decoded->world_from_camera.Matrix() - frame.world_from_camera.Matrix()).norm(), 1e-5);
  ASSERT_TRUE(decoded->depth.has_value());
  EXPECT_FLOAT_EQ((*decoded->depth)(10, 10), 1.25f);
  EXPECT_NEAR(decoded->color(10, 10).r, 40, 6) << "JPEG is lossy but close";
}

TEST(LegacyProtocolTest, AllZeroDepthMeansNoDepthAndNoTimestampIsMinusOne) {
  const SessionCalibration calibration =
      *legacy::DecodeCalibration(OriginalCalibrationBytes(), ProtocolLimits());
  Frame frame = TestFrame();
  frame.depth->Fill(0.0f);
  auto wire = EncodeWireFrame(frame);
  ASSERT_TRUE(wire.ok());
  wire->timestamp_s.reset();
  std::vector<std::uint8_t> header_bytes;
  auto message = legacy::EncodeFrame(*wire, calibration, &header_bytes);
  auto header = legacy::DecodeFrameHeader(header_bytes, calibration, true, ProtocolLimits());
  ASSERT_TRUE(header.ok());
  auto back = legacy::DecodeFrame(*message, *header, true);
  ASSERT_TRUE(back.ok());
  EXPECT_FALSE(back->timestamp_s.has_value());
  auto decoded = DecodeWireFrame(*back, calibration);
  ASSERT_TRUE(decoded.ok());
  EXPECT_FALSE(decoded->depth.has_value());
}

TEST(LegacyProtocolTest, UncompressedFramesDecode) {
  const SessionCalibration calibration =
      *legacy::DecodeCalibration(OriginalCalibrationBytes(), ProtocolLimits());
  WireFrame wire;
  wire.index = 2;
  wire.color_encoding = ImageEncoding::kRawBgr;
  wire.color_bytes.assign(64 * 48 * 3, 0);
  wire.color_bytes[0] = 10;  // B of pixel 0
  wire.color_bytes[2] = 30;  // R
  wire.depth_encoding = ImageEncoding::kRawU16;
  wire.depth_bytes.assign(64 * 48 * 2, 0);
  wire.depth_bytes[0] = 0xE8;  // 1000 mm
  wire.depth_bytes[1] = 0x03;
  auto decoded = DecodeWireFrame(wire, calibration);
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ(decoded->color(0, 0), (Rgb8{30, 0, 10}));
  ASSERT_TRUE(decoded->depth.has_value());
  EXPECT_FLOAT_EQ((*decoded->depth)(0, 0), 1.0f);
  // The header of an uncompressed frame must announce exactly the raw sizes.
  std::vector<std::uint8_t> h;
  for (std::int32_t v : {64 * 48 * 3, 64 * 48 * 2, 48, 64, 3, 48, 64, 1}) Append(&h, v);
  EXPECT_TRUE(legacy::DecodeFrameHeader(h, calibration, false, ProtocolLimits()).ok());
  h[0] ^= 1;
  EXPECT_FALSE(legacy::DecodeFrameHeader(h, calibration, false, ProtocolLimits()).ok());
}

TEST(LegacyProtocolTest, RejectsMalformedHeadersAndFrames) {
  const SessionCalibration calibration =
      *legacy::DecodeCalibration(OriginalCalibrationBytes(), ProtocolLimits());
  const ProtocolLimits limits;
  std::vector<std::uint8_t> h;
  for (std::int32_t v : {100, 50, 48, 64, 3, 48, 64, 1}) Append(&h, v);
  auto header = legacy::DecodeFrameHeader(h, calibration, true, limits);
  ASSERT_TRUE(header.ok());
  // Shapes that differ from the calibration.
  auto bad = h;
  bad[8] = 47;
  EXPECT_NE(
      legacy::DecodeFrameHeader(bad, calibration, true, limits).status().message().find("differ"),
      std::string::npos);
  // Negative and oversized image sizes.
  bad = h;
  const std::int32_t negative = -1, huge = 1 << 30;
  std::memcpy(bad.data(), &negative, 4);
  EXPECT_NE(
      legacy::DecodeFrameHeader(bad, calibration, true, limits).status().message().find("negative"),
      std::string::npos);
  std::memcpy(bad.data(), &huge, 4);
  EXPECT_NE(
      legacy::DecodeFrameHeader(bad, calibration, true, limits).status().message().find("limit"),
      std::string::npos);
  // Two images each within the message limit whose frame together is above it.
  ProtocolLimits small = limits;
  small.max_message_bytes = 6000;
  bad = h;
  for (int i = 0; i < 2; ++i) {
    const std::int32_t n = 4000;
    std::memcpy(bad.data() + 4 * i, &n, 4);
  }
  EXPECT_NE(legacy::DecodeFrameHeader(bad, calibration, true, small)
                .status()
                .message()
                .find("above the message limit"),
            std::string::npos);
  // A frame shorter than announced, and one whose pose is not rigid.
  std::vector<std::uint8_t> frame(header->FrameBytes(), 0);
  EXPECT_FALSE(legacy::DecodeFrame(std::span(frame).first(frame.size() - 1), *header, true).ok());
  EXPECT_NE(legacy::DecodeFrame(frame, *header, true).status().message().find("pose"),
            std::string::npos)
      << "an all-zero pose is not a rotation";
}

TEST(LegacyProtocolTest, Ack) {
  const auto ack = legacy::EncodeAck();
  EXPECT_TRUE(legacy::DecodeAck(ack).ok());
  const std::uint8_t one[4] = {1, 0, 0, 0};
  EXPECT_FALSE(legacy::DecodeAck(one).ok());
}

}  // namespace
}  // namespace hybridmap::net
