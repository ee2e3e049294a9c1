#include "hybridmap/drone/tello_protocol.h"

#include <gtest/gtest.h>

namespace hybridmap::drone {
namespace {

// Real state strings (the SDK guides' layout; samples of a Tello EDU and a Tello as published
// with tello_ros).
constexpr const char* kSdk13 =
    "pitch:0;roll:-1;yaw:0;vgx:0;vgy:0;vgz:0;templ:46;temph:49;tof:10;h:0;bat:100;baro:18.92;"
    "time:0;agx:-12.00;agy:16.00;agz:-993.00;\r\n";
constexpr const char* kSdk20 =
    "mid:-1;x:0;y:0;z:0;mpry:0,0,0;pitch:0;roll:5;yaw:-12;vgx:0;vgy:0;vgz:0;templ:63;temph:65;"
    "tof:93;h:80;bat:87;baro:102.47;time:14;agx:-3.00;agy:-95.00;agz:-999.00;\r\n";

TEST(TelloState, ParsesTheSdk13String) {
  auto s = ParseTelloState(kSdk13);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ(s->sdk, 1);
  EXPECT_EQ(s->roll_deg, -1);
  EXPECT_EQ(s->templ_c, 46);
  EXPECT_EQ(s->temph_c, 49);
  EXPECT_EQ(s->tof_cm, 10);
  EXPECT_EQ(s->battery_percent, 100);
  EXPECT_DOUBLE_EQ(s->baro_m, 18.92);
  EXPECT_DOUBLE_EQ(s->agz, -993.0);
  EXPECT_EQ(s->mid, -2);
}

TEST(TelloState, ParsesTheSdk20StringWithItsMissionPad) {
  auto s = ParseTelloState(kSdk20);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ(s->sdk, 2);
  EXPECT_EQ(s->mid, -1);
  EXPECT_EQ(s->yaw_deg, -12);
  EXPECT_EQ(s->tof_cm, 93);
  EXPECT_EQ(s->h_cm, 80);
  EXPECT_EQ(s->motor_time_s, 14);
  EXPECT_DOUBLE_EQ(s->agy, -95.0);
  EXPECT_NEAR(TelloTofHeightM(s->tof_cm), 0.913, 1e-9);
}

TEST(TelloState, FormatsWhatItParses) {
  for (const char* text : {kSdk13, kSdk20}) {
    auto s = ParseTelloState(text);
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(FormatTelloState(*s), text);
  }
}

TEST(TelloState, UnknownKeysOfLaterFirmwareAreIgnored) {
  auto s = ParseTelloState(std::string(kSdk13).insert(0, "extra:7;"));
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ(s->battery_percent, 100);
}

TEST(TelloState, MalformedStringsNameWhatIsWrong) {
  const auto error = [](const std::string& text) {
    auto s = ParseTelloState(text);
    EXPECT_FALSE(s.ok()) << text;
    return s.ok() ? std::string() : s.status().message();
  };
  EXPECT_NE(error("").find("empty"), std::string::npos);
  std::string no_tof = kSdk13;
  no_tof.replace(no_tof.find("tof:10;"), 7, "");
  EXPECT_NE(error(no_tof).find("no field 'tof'"), std::string::npos);
  std::string bad_bat = kSdk13;
  bad_bat.replace(bad_bat.find("bat:100"), 7, "bat:1x0");
  EXPECT_NE(error(bad_bat).find("'bat'"), std::string::npos);
  std::string high_bat = kSdk13;
  high_bat.replace(high_bat.find("bat:100"), 7, "bat:180");
  EXPECT_NE(error(high_bat).find("[0, 100]"), std::string::npos);
  EXPECT_NE(error("pitch0;roll:1;").find("key:value"), std::string::npos);
  std::string bad_mpry = kSdk20;
  bad_mpry.replace(bad_mpry.find("mpry:0,0,0"), 10, "mpry:0,0");
  EXPECT_NE(error(bad_mpry).find("'mpry'"), std::string::npos);
  // Bytes that are no text at all.
  const std::string garbage("\x01\xff\x00\x7f:;;:\x80", 9);
  EXPECT_FALSE(ParseTelloState(garbage).ok());
}

TEST(TelloReply, TellsOkErrorsAndValues) {
  EXPECT_EQ(ParseTelloReply("ok").kind, TelloReply::Kind::kOk);
  EXPECT_EQ(ParseTelloReply("ok\r\n").kind, TelloReply::Kind::kOk);
  EXPECT_EQ(ParseTelloReply("error Motor stop").kind, TelloReply::Kind::kError);
  EXPECT_EQ(ParseTelloReply("error Not joystick").kind, TelloReply::Kind::kError);
  EXPECT_EQ(ParseTelloReply("out of range").kind, TelloReply::Kind::kError);
  EXPECT_EQ(ParseTelloReply("unknown command: hop").kind, TelloReply::Kind::kError);
  const TelloReply battery = ParseTelloReply("87\r\n");
  EXPECT_EQ(battery.kind, TelloReply::Kind::kValue);
  EXPECT_EQ(battery.text, "87");
}

TEST(TelloCommand, ChecksTheGuidesArgumentsAndRanges) {
  EXPECT_TRUE(ParseTelloCommand("command").ok());
  EXPECT_TRUE(ParseTelloCommand("takeoff").ok());
  EXPECT_TRUE(ParseTelloCommand("up 20").ok());
  EXPECT_TRUE(ParseTelloCommand("forward 500").ok());
  EXPECT_TRUE(ParseTelloCommand("cw 360").ok());
  EXPECT_TRUE(ParseTelloCommand("go 50 0 -30 60").ok());
  EXPECT_TRUE(ParseTelloCommand("flip b").ok());
  EXPECT_TRUE(ParseTelloCommand("battery?").ok());
  auto rc = ParseTelloCommand("rc -100 20 0 100");
  ASSERT_TRUE(rc.ok());
  EXPECT_FALSE(rc->replies());
  EXPECT_EQ(rc->values, (std::vector<int>{-100, 20, 0, 100}));

  const auto message = [](const char* text) {
    auto c = ParseTelloCommand(text);
    EXPECT_FALSE(c.ok()) << text;
    return c.ok() ? std::string() : c.status().message();
  };
  EXPECT_NE(message("forward 10").find("out of range"), std::string::npos);
  EXPECT_NE(message("speed 101").find("out of range"), std::string::npos);
  EXPECT_NE(message("rc 0 0 0 101").find("out of range"), std::string::npos);
  EXPECT_NE(message("go 10 10 10 50").find("[-20, 20]"), std::string::npos);
  EXPECT_NE(message("up").find("arguments"), std::string::npos);
  EXPECT_NE(message("takeoff now").find("arguments"), std::string::npos);
  EXPECT_NE(message("up ten").find("not an integer"), std::string::npos);
  EXPECT_NE(message("flip x").find("flip"), std::string::npos);
  EXPECT_EQ(ParseTelloCommand("hop 3").status().code(), StatusCode::kNotFound);
  EXPECT_FALSE(ParseTelloCommand("").ok());
}

TEST(TelloCommand, RcIsClamped) { EXPECT_EQ(TelloRcCommand(-300, 50, 0, 101), "rc -100 50 0 100"); }

}  // namespace
}  // namespace hybridmap::drone
