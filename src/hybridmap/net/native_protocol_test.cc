#include "hybridmap/net/native_protocol.h"

#include <gtest/gtest.h>

#include <cstring>

namespace hybridmap::net {
namespace {

using native::MessageType;

const PinholeCamera kCam{64, 48, 50.0, 51.0, 31.5, 23.5};

TEST(NativeProtocolTest, HeaderLayoutAndValidation) {
  const std::uint8_t payload[3] = {1, 2, 3};
  const auto m = native::EncodeMessage(MessageType::kFrameAck, payload);
  ASSERT_EQ(m.size(), native::kHeaderBytes + 3);
  EXPECT_EQ(std::string(m.begin(), m.begin() + 4), "HMAP");
  EXPECT_EQ(m[4], 1);  // version
  EXPECT_EQ(m[6], 4);  // type
  EXPECT_EQ(m[8], 3);  // length
  ProtocolLimits limits;
  auto header = native::DecodeHeader(std::span(m).first(12), limits);
  ASSERT_TRUE(header.ok());
  EXPECT_EQ(header->type, MessageType::kFrameAck);
  EXPECT_EQ(header->length, 3u);
  auto bad = m;
  bad[0] = 'X';
  EXPECT_NE(native::DecodeHeader(std::span(bad).first(12), limits).status().message().find("magic"),
            std::string::npos);
  bad = m;
  bad[4] = 9;
  EXPECT_NE(
      native::DecodeHeader(std::span(bad).first(12), limits).status().message().find("version"),
      std::string::npos);
  // Told apart from malformed bytes: the server answers it with ErrorCode::kUnsupportedVersion.
  EXPECT_EQ(native::DecodeHeader(std::span(bad).first(12), limits).status().code(),
            StatusCode::kUnimplemented);
  bad = m;
  bad[6] = 99;
  EXPECT_NE(native::DecodeHeader(std::span(bad).first(12), limits).status().message().find("type"),
            std::string::npos);
  limits.max_message_bytes = 2;
  EXPECT_NE(native::DecodeHeader(std::span(m).first(12), limits).status().message().find("limit"),
            std::string::npos);
}

TEST(NativeProtocolTest, FramerReassemblesAnySplit) {
  std::vector<std::uint8_t> stream;
  for (std::uint64_t seq = 0; seq < 5; ++seq) {
    const auto m = native::EncodeMessage(
        MessageType::kFrameAck, native::EncodeFrameAck({seq, native::FrameResult::kQueued, ""}));
    stream.insert(stream.end(), m.begin(), m.end());
  }
  for (size_t piece : {size_t{1}, size_t{5}, size_t{13}, stream.size()}) {
    native::MessageFramer framer{ProtocolLimits()};
    std::vector<std::uint64_t> got;
    for (size_t off = 0; off < stream.size(); off += piece) {
      framer.Feed(std::span(stream).subspan(off, std::min(piece, stream.size() - off)));
      for (;;) {
        auto next = framer.Next();
        ASSERT_TRUE(next.ok());
        if (!next->has_value()) break;
        got.push_back(native::DecodeFrameAck((*next)->payload)->sequence);
      }
    }
    EXPECT_EQ(got, (std::vector<std::uint64_t>{0, 1, 2, 3, 4})) << "piece " << piece;
    EXPECT_EQ(framer.buffered(), 0u);
  }
}

TEST(NativeProtocolTest, FramerRejectsAnOversizedMessageBeforeItsPayloadArrives) {
  ProtocolLimits limits;
  limits.max_message_bytes = 1000;
  native::MessageFramer framer(limits);
  std::vector<std::uint8_t> header = native::EncodeMessage(MessageType::kFrame, {});
  const std::uint32_t huge = 2000000000u;
  std::memcpy(header.data() + 8, &huge, 4);
  framer.Feed(header);
  auto next = framer.Next();
  ASSERT_FALSE(next.ok());
  EXPECT_NE(next.status().message().find("limit"), std::string::npos);
  EXPECT_FALSE(framer.Next().ok()) << "the error sticks";
}

TEST(NativeProtocolTest, HelloRoundTripAndValidation) {
  native::Hello hello;
  hello.client_name = "tello";
  hello.access_token = "secret";
  hello.calibration.color_camera = kCam;
  hello.calibration.depth_camera = kCam.Scaled(32, 24);
  hello.gravity_aligned = true;
  hello.max_in_flight = 3;
  const ProtocolLimits limits;
  auto back = native::DecodeHello(native::EncodeHello(hello), limits);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->client_name, "tello");
  EXPECT_EQ(back->access_token, "secret");
  EXPECT_EQ(back->calibration.color_camera, kCam);
  EXPECT_EQ(*back->calibration.depth_camera, kCam.Scaled(32, 24));
  EXPECT_TRUE(back->gravity_aligned);
  EXPECT_EQ(back->max_in_flight, 3);
  hello.calibration.depth_camera.reset();
  auto mono = native::DecodeHello(native::EncodeHello(hello), limits);
  ASSERT_TRUE(mono.ok());
  EXPECT_FALSE(mono->calibration.depth_camera.has_value());
  // Truncated, trailing bytes, a bad camera, an oversized string.
  auto bytes = native::EncodeHello(hello);
  EXPECT_EQ(native::DecodeHello(std::span(bytes).first(bytes.size() - 1), limits).status().code(),
            StatusCode::kDataLoss);
  auto longer = bytes;
  longer.push_back(0);
  EXPECT_NE(native::DecodeHello(longer, limits).status().message().find("trailing"),
            std::string::npos);
  hello.calibration.color_camera.fx = -1;
  EXPECT_NE(native::DecodeHello(native::EncodeHello(hello), limits).status().message().find("fx"),
            std::string::npos);
  hello.calibration.color_camera = kCam;
  hello.client_name = std::string(5000, 'x');
  EXPECT_NE(
      native::DecodeHello(native::EncodeHello(hello), limits).status().message().find("limit"),
      std::string::npos);
}

TEST(NativeProtocolTest, FrameRoundTripAndValidation) {
  native::FramePayload p;
  p.sequence = 42;
  p.frame.index = 7;
  p.frame.timestamp_s = 3.25;
  p.frame.world_from_camera =
      Rigid3d(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitY()).toRotationMatrix(),
              Eigen::Vector3d(1, 2, 3));
  p.frame.color_bytes = {1, 2, 3, 4};
  p.frame.depth_bytes = {5, 6};
  const ProtocolLimits limits;
  auto back = native::DecodeFrame(native::EncodeFrame(p), limits);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->sequence, 42u);
  EXPECT_EQ(back->frame.index, 7);
  EXPECT_EQ(*back->frame.timestamp_s, 3.25);
  EXPECT_LT((back->frame.world_from_camera.Matrix() - p.frame.world_from_camera.Matrix()).norm(),
            1e-12);
  EXPECT_EQ(back->frame.color_bytes, p.frame.color_bytes);
  EXPECT_EQ(back->frame.depth_bytes, p.frame.depth_bytes);
  // Empty colour is rejected; a non-rigid pose is rejected.
  auto no_color = p;
  no_color.frame.color_bytes.clear();
  EXPECT_FALSE(native::DecodeFrame(native::EncodeFrame(no_color), limits).ok());
  auto bytes = native::EncodeFrame(p);
  const double two = 2.0;
  std::memcpy(bytes.data() + 8 + 4 + 1 + 8, &two, 8);  // pose(0, 0)
  EXPECT_NE(native::DecodeFrame(bytes, limits).status().message().find("pose"), std::string::npos);
  // A colour length beyond the payload.
  bytes = native::EncodeFrame(p);
  const std::uint32_t big = 1000;
  std::memcpy(bytes.data() + 8 + 4 + 1 + 8 + 128 + 1, &big, 4);
  EXPECT_EQ(native::DecodeFrame(bytes, limits).status().code(), StatusCode::kDataLoss);
}

TEST(NativeProtocolTest, SmallMessagesRoundTrip) {
  auto ha = native::DecodeHelloAck(native::EncodeHelloAck({99, 5}));
  ASSERT_TRUE(ha.ok());
  EXPECT_EQ(ha->session_id, 99u);
  EXPECT_EQ(ha->max_in_flight, 5);
  auto fa = native::DecodeFrameAck(native::EncodeFrameAck({3, native::FrameResult::kDropped, ""}));
  ASSERT_TRUE(fa.ok());
  EXPECT_EQ(fa->result, native::FrameResult::kDropped);
  auto rejected = native::DecodeFrameAck(
      native::EncodeFrameAck({4, native::FrameResult::kRejected, "colour image is 1x1"}));
  ASSERT_TRUE(rejected.ok());
  EXPECT_EQ(rejected->reason, "colour image is 1x1");
  std::vector<std::uint8_t> bad_ack = native::EncodeFrameAck({3, native::FrameResult::kQueued, ""});
  bad_ack[8] = 9;  // the result
  EXPECT_FALSE(native::DecodeFrameAck(bad_ack).ok());
  auto ea = native::DecodeEndAck(native::EncodeEndAck({10, 7, 1, 2}));
  ASSERT_TRUE(ea.ok());
  EXPECT_EQ(ea->frames_fused, 7u);
  EXPECT_EQ(ea->frames_rejected, 2u);
  const ProtocolLimits limits;
  auto err = native::DecodeError(
      native::EncodeError({native::ErrorCode::kUnauthorised, "wrong token"}), limits);
  ASSERT_TRUE(err.ok());
  EXPECT_EQ(err->reason, "wrong token");
  auto sub = native::DecodeSubscribe(
      native::EncodeSubscribe(native::kChannelMesh | native::kChannelStats));
  ASSERT_TRUE(sub.ok());
  EXPECT_EQ(*sub, 3u);
  EXPECT_FALSE(native::DecodeSubscribe(native::EncodeSubscribe(64)).ok());
  auto update =
      native::DecodeMapUpdate(native::EncodeMapUpdate({"session-1", 12, {1, 2, 3}}), limits);
  ASSERT_TRUE(update.ok()) << update.status().ToString();
  EXPECT_EQ(update->map_name, "session-1");
  EXPECT_EQ(update->frames_fused, 12u);
  EXPECT_EQ(update->glb.size(), 3u);
  auto update_bytes = native::EncodeMapUpdate({"m", 1, {1, 2, 3}});
  update_bytes.pop_back();
  EXPECT_EQ(native::DecodeMapUpdate(update_bytes, limits).status().code(), StatusCode::kDataLoss);
  auto text = native::DecodeText(native::EncodeText("out/session-1"), 100);
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(*text, "out/session-1");
}

}  // namespace
}  // namespace hybridmap::net
