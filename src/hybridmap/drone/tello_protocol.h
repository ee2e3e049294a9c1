#pragma once
/// The Tello SDK's text protocol (Ryze Tello SDK 1.3 and 2.0 user guides), both ends of it:
/// state strings (parsed by the drone link, written by the emulator), command replies, and the
/// commands themselves with the guide's ranges (checked by the emulator, built by the client).
/// Pure functions over strings: no sockets here.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap::drone {

/// The Tello's UDP ports: commands (and replies) on 8889 of the drone, state to 8890 and video
/// to 11111 of the client.
inline constexpr int kTelloCommandPort = 8889;
inline constexpr int kTelloStatePort = 8890;
inline constexpr int kTelloVideoPort = 11111;
inline constexpr const char* kTelloAddress = "192.168.10.1";
/// Video datagrams are at most this long; a shorter one ends a frame.
inline constexpr size_t kTelloVideoDatagram = 1460;

/// One state string. SDK 1.3: pitch;roll;yaw;vgx;vgy;vgz;templ;temph;tof;h;bat;baro;time;
/// agx;agy;agz. SDK 2.0 prefixes the mission pad's mid;x;y;z;mpry.
struct TelloState {
  int sdk = 1;  // 1 (SDK 1.3) or 2 (SDK 2.0: the mission-pad fields are present)
  // Mission pad (SDK 2.0): -2 detection off, -1 none seen; position (cm) and attitude (deg)
  // relative to it.
  int mid = -2;
  int x_cm = 0, y_cm = 0, z_cm = 0;
  std::array<int, 3> mpry{0, 0, 0};
  int pitch_deg = 0, roll_deg = 0, yaw_deg = 0;
  int vgx = 0, vgy = 0, vgz = 0;  // velocity, dm/s as commonly reported
  int templ_c = 0, temph_c = 0;   // lowest and highest temperature (Celsius)
  int tof_cm = 0;                 // downward time of flight (cm; 10 on the ground)
  int h_cm = 0;                   // height from take-off (cm)
  int battery_percent = 0;
  double baro_m = 0;  // barometric altitude (m)
  int motor_time_s = 0;
  double agx = 0, agy = 0, agz = 0;  // acceleration (0.001 g)
};

/// Parses one state string ("key:value;" pairs, a trailing "\r\n" allowed). Unknown keys are
/// ignored (later firmware adds some); a missing SDK 1.3 field, a value that is not a number or
/// one outside its range is InvalidArgument naming the field.
StatusOr<TelloState> ParseTelloState(std::string_view text);
/// The state string as the Tello writes it (SDK 1.3 or 2.0 by `state.sdk`), with ";\r\n".
std::string FormatTelloState(const TelloState& state);

/// The original client's height from `tof`: (tof - 10) * 1.1 / 100 metres (its empirical
/// offset and scale, reference of the sim's sensor model).
double TelloTofHeightM(int tof_cm);

/// A reply on the command port: "ok", "error[ ...]" or the value of a read command.
struct TelloReply {
  enum class Kind { kOk, kError, kValue } kind = Kind::kOk;
  std::string text;  // trimmed
  bool ok() const { return kind == Kind::kOk; }
};
TelloReply ParseTelloReply(std::string_view text);

/// A command as the SDK guide defines it: its name, its numeric or word arguments, and what it
/// is. `ParseTelloCommand` checks the count and the ranges ("forward 10" is out of range:
/// moves are 20-500 cm).
struct TelloCommand {
  enum class Kind {
    kControl,  // command, takeoff, land, streamon/off, emergency, stop, moves, turns, go, ...
    kSet,      // speed, rc, wifi, port, mon/moff, ...
    kRead,     // speed?, battery?, ...
  } kind = Kind::kControl;
  std::string name;
  std::vector<std::string> words;  // the arguments as written
  std::vector<int> values;         // the numeric ones (every argument but flip's and wifi's)
  /// rc gets no reply.
  bool replies() const { return name != "rc"; }
};
StatusOr<TelloCommand> ParseTelloCommand(std::string_view text);

/// "rc a b c d" with each value clamped to [-100, 100]: left/right, forward/back, up/down, yaw.
std::string TelloRcCommand(int roll, int pitch, int throttle, int yaw);

}  // namespace hybridmap::drone
