#include "hybridmap/drone/h264.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hybridmap/sim/simulator.h"

namespace hybridmap::drone {
namespace {

// Frames of a sim drone flight (an empty room, 320x240): real texture and motion.
std::vector<ColorImage> Flight(int frames) {
  sim::SimOptions o;
  o.people = 0;
  o.width = 320;
  o.height = 240;
  o.frames = frames;
  o.fps = 30;
  auto sim = sim::Simulator::Create(o);
  EXPECT_TRUE(sim.ok()) << sim.status().message();
  std::vector<ColorImage> out;
  sim::SimFrame f;
  for (int i = 0; i < frames; ++i) {
    EXPECT_TRUE((*sim)->Render(i, &f).ok());
    out.push_back(f.color);
  }
  return out;
}

double Psnr(const ColorImage& a, const ColorImage& b) {
  double se = 0;
  for (size_t p = 0; p < a.size(); ++p) {
    const Rgb8 x = a.data()[p], y = b.data()[p];
    se += std::pow(x.r - y.r, 2) + std::pow(x.g - y.g, 2) + std::pow(x.b - y.b, 2);
  }
  const double mse = se / (3.0 * static_cast<double>(a.size()));
  return 10 * std::log10(255.0 * 255.0 / std::max(mse, 1e-9));
}

H264EncoderOptions Small() {
  H264EncoderOptions o;
  o.width = 320;
  o.height = 240;
  o.keyframe_interval = 10;
  o.bit_rate = 1'000'000;
  return o;
}

TEST(H264, PacketsAreAtMost1460BytesAndTheLastIsShort) {
  for (size_t n : {1u, 1459u, 1460u, 1461u, 2920u, 5000u}) {
    std::vector<std::uint8_t> unit(n, 7);
    const auto packets = PacketizeAccessUnit(unit);
    size_t total = 0;
    for (const auto& p : packets) {
      EXPECT_LE(p.size(), 1460u);
      total += p.size();
    }
    const bool padded = n % 1460 == 0;
    EXPECT_EQ(total, n + padded);
    EXPECT_LT(packets.back().size(), 1460u) << n;
    AccessUnitAssembler assembler;
    std::optional<std::vector<std::uint8_t>> back;
    for (size_t i = 0; i < packets.size(); ++i) {
      back = assembler.Add(packets[i]);
      EXPECT_EQ(back.has_value(), i + 1 == packets.size());
    }
    ASSERT_TRUE(back);
    if (padded) unit.push_back(0);
    EXPECT_EQ(*back, unit);
  }
}

TEST(H264, AStreamWithoutShortDatagramsIsDroppedNotHoarded) {
  AccessUnitAssembler assembler(1460, 10 * 1460);
  std::vector<std::uint8_t> full(1460, 1);
  for (int i = 0; i < 50; ++i) EXPECT_FALSE(assembler.Add(full));
  EXPECT_FALSE(assembler.Add(std::vector<std::uint8_t>(10, 1)));
  EXPECT_EQ(assembler.dropped_units(), 1);
  // The next unit comes through.
  EXPECT_TRUE(assembler.Add(std::vector<std::uint8_t>(10, 1)));
}

TEST(H264, EncodedFlightDecodesFaithfullyWithKeyFramesAtTheInterval) {
  const std::vector<ColorImage> frames = Flight(25);
  auto encoder = H264Encoder::Create(Small());
  ASSERT_TRUE(encoder.ok()) << encoder.status().message();
  auto decoder = H264Decoder::Create();
  ASSERT_TRUE(decoder.ok());
  int keys = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    bool key = false;
    auto unit = (*encoder)->Encode(frames[i], &key);
    ASSERT_TRUE(unit.ok()) << unit.status().message();
    EXPECT_EQ(key, i % 10 == 0) << i;
    keys += key;
    AccessUnitAssembler assembler;
    std::optional<std::vector<std::uint8_t>> back;
    for (const auto& p : PacketizeAccessUnit(*unit)) back = assembler.Add(p);
    ASSERT_TRUE(back);
    auto picture = (*decoder)->Decode(*back);
    ASSERT_TRUE(picture.ok()) << picture.status().message();
    ASSERT_TRUE(picture->has_value()) << i;
    EXPECT_FALSE((*picture)->damaged) << i;
    EXPECT_EQ((*picture)->keyframe, key);
    EXPECT_EQ((*picture)->rgb.width(), 320);
    EXPECT_GT(Psnr((*picture)->rgb, frames[i]), 30.0) << i;
  }
  EXPECT_EQ(keys, 3);
  EXPECT_EQ((*decoder)->errors(), 0);
}

TEST(H264, AForcedKeyFrameIsAnIdrFrame) {
  const std::vector<ColorImage> frames = Flight(4);
  auto encoder = H264Encoder::Create(Small());
  ASSERT_TRUE(encoder.ok());
  bool key = false;
  ASSERT_TRUE((*encoder)->Encode(frames[0], &key).ok());
  EXPECT_TRUE(key);
  ASSERT_TRUE((*encoder)->Encode(frames[1], &key).ok());
  EXPECT_FALSE(key);
  ASSERT_TRUE((*encoder)->Encode(frames[2], &key, true).ok());
  EXPECT_TRUE(key);
  ASSERT_TRUE((*encoder)->Encode(frames[3], &key).ok());
  EXPECT_FALSE(key);
}

TEST(H264, ALostDatagramDamagesPicturesUntilTheNextKeyFrame) {
  const std::vector<ColorImage> frames = Flight(25);
  auto encoder = H264Encoder::Create(Small());
  ASSERT_TRUE(encoder.ok());
  auto decoder = H264Decoder::Create();
  ASSERT_TRUE(decoder.ok());
  std::vector<bool> damaged;
  for (size_t i = 0; i < frames.size(); ++i) {
    auto unit = (*encoder)->Encode(frames[i]);
    ASSERT_TRUE(unit.ok());
    auto packets = PacketizeAccessUnit(*unit, 200);  // small datagrams: several per frame
    // Frame 3 loses a datagram in its middle, frame 14 its first.
    if (i == 3 && packets.size() > 2) packets.erase(packets.begin() + 1);
    if (i == 14) packets.erase(packets.begin());
    std::vector<std::uint8_t> joined;
    for (const auto& p : packets) joined.insert(joined.end(), p.begin(), p.end());
    auto picture = (*decoder)->Decode(joined);
    ASSERT_TRUE(picture.ok()) << picture.status().message();
    damaged.push_back(!picture->has_value() || (*picture)->damaged);
  }
  for (size_t i = 0; i < damaged.size(); ++i) {
    const bool expected = (i >= 3 && i < 10) || (i >= 14 && i < 20);
    EXPECT_EQ(damaged[i], expected) << "picture " << i;
  }
  EXPECT_GE((*decoder)->errors(), 2);
}

TEST(H264, TheCaptureStampRidesBeforeThePictureAndDecodersIgnoreIt) {
  const std::vector<ColorImage> frames = Flight(3);
  auto encoder = H264Encoder::Create(Small());
  ASSERT_TRUE(encoder.ok());
  auto decoder = H264Decoder::Create();
  ASSERT_TRUE(decoder.ok());
  for (int i = 0; i < 3; ++i) {
    auto unit = (*encoder)->Encode(frames[static_cast<size_t>(i)]);
    ASSERT_TRUE(unit.ok());
    EXPECT_FALSE(FindCaptureStamp(*unit));
    std::vector<std::uint8_t> stamped = CaptureStampNal({1766000000.123456 + i, 40 + i});
    stamped.insert(stamped.end(), unit->begin(), unit->end());
    const std::optional<CaptureStamp> stamp = FindCaptureStamp(stamped);
    ASSERT_TRUE(stamp);
    EXPECT_NEAR(stamp->time_s, 1766000000.123456 + i, 1e-6);
    EXPECT_EQ(stamp->index, 40 + i);
    auto picture = (*decoder)->Decode(stamped);
    ASSERT_TRUE(picture.ok());
    ASSERT_TRUE(picture->has_value());
    EXPECT_FALSE((*picture)->damaged);
    EXPECT_GT(Psnr((*picture)->rgb, frames[static_cast<size_t>(i)]), 30.0);
  }
  EXPECT_EQ((*decoder)->errors(), 0);
}

TEST(H264, GarbageNeverCrashesTheDecoder) {
  auto decoder = H264Decoder::Create();
  ASSERT_TRUE(decoder.ok());
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    std::vector<std::uint8_t> junk(rng() % 3000);
    for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
    if (i % 2 == 0 && junk.size() > 4) {
      junk[0] = junk[1] = junk[2] = 0;
      junk[3] = 1;
    }
    auto picture = (*decoder)->Decode(junk);
    ASSERT_TRUE(picture.ok()) << picture.status().message();
    if (picture->has_value()) {
      EXPECT_TRUE((*picture)->damaged);
    }
  }
}

TEST(H264, BadEncoderOptionsAreErrors) {
  H264EncoderOptions o = Small();
  o.width = 321;
  EXPECT_FALSE(H264Encoder::Create(o).ok());
  o = Small();
  o.fps = 0;
  EXPECT_FALSE(H264Encoder::Create(o).ok());
  auto encoder = H264Encoder::Create(Small());
  ASSERT_TRUE(encoder.ok());
  EXPECT_FALSE((*encoder)->Encode(ColorImage(64, 48)).ok());
}

}  // namespace
}  // namespace hybridmap::drone
