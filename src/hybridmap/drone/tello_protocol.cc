#include "hybridmap/drone/tello_protocol.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>

namespace hybridmap::drone {

namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r' ||
                        s.front() == '\n' || s.front() == '\0'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' ||
                        s.back() == '\n' || s.back() == '\0'))
    s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> Split(std::string_view s, char by) {
  std::vector<std::string_view> out;
  size_t start = 0;
  for (;;) {
    const size_t at = s.find(by, start);
    out.push_back(
        s.substr(start, at == std::string_view::npos ? std::string_view::npos : at - start));
    if (at == std::string_view::npos) break;
    start = at + 1;
  }
  return out;
}

// Printable for an error message: at most 40 characters, control bytes as '?'.
std::string Shown(std::string_view s) {
  std::string out(s.substr(0, 40));
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  }
  if (s.size() > 40) out += "...";
  return out;
}

std::optional<int> ToInt(std::string_view s) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  int v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

std::optional<double> ToDouble(std::string_view s) {
  s = Trim(s);
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty() || !std::isfinite(v))
    return std::nullopt;
  return v;
}

struct IntField {
  const char* key;
  int TelloState::*member;
  int lo, hi;
};
struct RealField {
  const char* key;
  double TelloState::*member;
  double lo, hi;
};

// Ranges generous enough for any real reading, tight enough to reject garbage.
constexpr IntField kIntFields[] = {
    {"pitch", &TelloState::pitch_deg, -180, 180},  {"roll", &TelloState::roll_deg, -180, 180},
    {"yaw", &TelloState::yaw_deg, -180, 360},      {"vgx", &TelloState::vgx, -1000, 1000},
    {"vgy", &TelloState::vgy, -1000, 1000},        {"vgz", &TelloState::vgz, -1000, 1000},
    {"templ", &TelloState::templ_c, -50, 150},     {"temph", &TelloState::temph_c, -50, 150},
    {"tof", &TelloState::tof_cm, 0, 10000},        {"h", &TelloState::h_cm, -10000, 10000},
    {"bat", &TelloState::battery_percent, 0, 100}, {"time", &TelloState::motor_time_s, 0, 1000000},
};
constexpr RealField kRealFields[] = {
    {"baro", &TelloState::baro_m, -1000, 10000},
    {"agx", &TelloState::agx, -100000, 100000},
    {"agy", &TelloState::agy, -100000, 100000},
    {"agz", &TelloState::agz, -100000, 100000},
};

}  // namespace

StatusOr<TelloState> ParseTelloState(std::string_view text) {
  const std::string_view body = Trim(text);
  if (body.empty()) return InvalidArgumentError("Tello state: an empty string");
  std::map<std::string_view, std::string_view> fields;
  for (std::string_view pair : Split(body, ';')) {
    pair = Trim(pair);
    if (pair.empty()) continue;
    const size_t colon = pair.find(':');
    if (colon == std::string_view::npos || colon == 0)
      return InvalidArgumentError(
          fmt::format("Tello state: '{}' is not a key:value pair", Shown(pair)));
    fields[Trim(pair.substr(0, colon))] = Trim(pair.substr(colon + 1));
  }
  TelloState s;
  for (const IntField& f : kIntFields) {
    const auto it = fields.find(f.key);
    if (it == fields.end())
      return InvalidArgumentError(
          fmt::format("Tello state: no field '{}' in '{}'", f.key, Shown(body)));
    const std::optional<int> v = ToInt(it->second);
    if (!v || *v < f.lo || *v > f.hi)
      return InvalidArgumentError(
          fmt::format("Tello state: field '{}' is '{}', not an integer in "
                      "[{}, {}]",
                      f.key, Shown(it->second), f.lo, f.hi));
    s.*f.member = *v;
  }
  for (const RealField& f : kRealFields) {
    const auto it = fields.find(f.key);
    if (it == fields.end())
      return InvalidArgumentError(
          fmt::format("Tello state: no field '{}' in '{}'", f.key, Shown(body)));
    const std::optional<double> v = ToDouble(it->second);
    if (!v || *v < f.lo || *v > f.hi)
      return InvalidArgumentError(
          fmt::format("Tello state: field '{}' is '{}', not a number in "
                      "[{}, {}]",
                      f.key, Shown(it->second), f.lo, f.hi));
    s.*f.member = *v;
  }
  // SDK 2.0: the mission pad's fields lead ("the leading m").
  if (fields.count("mid")) {
    s.sdk = 2;
    const auto get = [&](const char* key, int lo, int hi, int* out) -> Status {
      const auto it = fields.find(key);
      if (it == fields.end())
        return InvalidArgumentError(
            fmt::format("Tello state (SDK 2.0): no field '{}' after 'mid'", key));
      const std::optional<int> v = ToInt(it->second);
      if (!v || *v < lo || *v > hi)
        return InvalidArgumentError(
            fmt::format("Tello state: field '{}' is '{}', not an integer in [{}, {}]", key,
                        Shown(it->second), lo, hi));
      *out = *v;
      return Status::Ok();
    };
    HM_RETURN_IF_ERROR(get("mid", -2, 100, &s.mid));
    HM_RETURN_IF_ERROR(get("x", -10000, 10000, &s.x_cm));
    HM_RETURN_IF_ERROR(get("y", -10000, 10000, &s.y_cm));
    HM_RETURN_IF_ERROR(get("z", -10000, 10000, &s.z_cm));
    const auto it = fields.find("mpry");
    if (it == fields.end())
      return InvalidArgumentError("Tello state (SDK 2.0): no field 'mpry' after 'mid'");
    const std::vector<std::string_view> parts = Split(it->second, ',');
    if (parts.size() != 3)
      return InvalidArgumentError(fmt::format(
          "Tello state: field 'mpry' is '{}', not three integers 'p,r,y'", Shown(it->second)));
    for (int k = 0; k < 3; ++k) {
      const std::optional<int> v = ToInt(parts[static_cast<size_t>(k)]);
      if (!v || *v < -360 || *v > 360)
        return InvalidArgumentError(fmt::format(
            "Tello state: field 'mpry' is '{}', not three integers 'p,r,y'", Shown(it->second)));
      s.mpry[static_cast<size_t>(k)] = *v;
    }
  }
  return s;
}

std::string FormatTelloState(const TelloState& s) {
  std::string out;
  if (s.sdk >= 2) {
    out += fmt::format("mid:{};x:{};y:{};z:{};mpry:{},{},{};", s.mid, s.x_cm, s.y_cm, s.z_cm,
                       s.mpry[0], s.mpry[1], s.mpry[2]);
  }
  out += fmt::format(
      "pitch:{};roll:{};yaw:{};vgx:{};vgy:{};vgz:{};templ:{};temph:{};tof:{};h:{};bat:{};"
      "baro:{:.2f};time:{};agx:{:.2f};agy:{:.2f};agz:{:.2f};\r\n",
      s.pitch_deg, s.roll_deg, s.yaw_deg, s.vgx, s.vgy, s.vgz, s.templ_c, s.temph_c, s.tof_cm,
      s.h_cm, s.battery_percent, s.baro_m, s.motor_time_s, s.agx, s.agy, s.agz);
  return out;
}

double TelloTofHeightM(int tof_cm) { return (tof_cm - 10) * 1.1 / 100.0; }

TelloReply ParseTelloReply(std::string_view text) {
  TelloReply r;
  r.text = std::string(Trim(text));
  std::string lower = r.text;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "ok") {
    r.kind = TelloReply::Kind::kOk;
  } else if (lower.rfind("error", 0) == 0 || lower.rfind("out of range", 0) == 0 ||
             lower.rfind("unknown command", 0) == 0) {
    r.kind = TelloReply::Kind::kError;
  } else {
    r.kind = TelloReply::Kind::kValue;
  }
  return r;
}

StatusOr<TelloCommand> ParseTelloCommand(std::string_view text) {
  const std::string_view body = Trim(text);
  std::vector<std::string_view> parts;
  for (std::string_view p : Split(body, ' ')) {
    if (!Trim(p).empty()) parts.push_back(Trim(p));
  }
  if (parts.empty()) return InvalidArgumentError("Tello command: an empty command");
  TelloCommand c;
  c.name = std::string(parts[0]);
  for (size_t i = 1; i < parts.size(); ++i) c.words.emplace_back(parts[i]);
  const auto count = [&](size_t lo, size_t hi) -> Status {
    if (c.words.size() < lo || c.words.size() > hi)
      return InvalidArgumentError(
          fmt::format("Tello command '{}': {} arguments, wants {}", Shown(body), c.words.size(),
                      lo == hi ? std::to_string(lo) : fmt::format("{} to {}", lo, hi)));
    return Status::Ok();
  };
  const auto ints = [&](size_t first, size_t n, int lo, int hi) -> Status {
    for (size_t i = first; i < first + n && i < c.words.size(); ++i) {
      const std::optional<int> v = ToInt(c.words[i]);
      if (!v)
        return InvalidArgumentError(fmt::format("Tello command '{}': '{}' is not an integer",
                                                Shown(body), Shown(c.words[i])));
      if (*v < lo || *v > hi)
        return InvalidArgumentError(fmt::format("Tello command '{}': {} is out of range [{}, {}]",
                                                Shown(body), *v, lo, hi));
      c.values.push_back(*v);
    }
    return Status::Ok();
  };
  const std::string& n = c.name;
  static const char* kBare[] = {"command",   "takeoff",  "land",   "streamon", "streamoff",
                                "emergency", "stop",     "mon",    "moff",     "motoron",
                                "motoroff",  "throwfly", "reboot", "keepalive"};
  static const char* kReads[] = {"speed?",    "battery?", "time?",         "wifi?",
                                 "sdk?",      "sn?",      "height?",       "temp?",
                                 "attitude?", "baro?",    "acceleration?", "tof?"};
  if (std::find(std::begin(kBare), std::end(kBare), n) != std::end(kBare)) {
    HM_RETURN_IF_ERROR(count(0, 0));
    c.kind = TelloCommand::Kind::kControl;
  } else if (std::find(std::begin(kReads), std::end(kReads), n) != std::end(kReads)) {
    HM_RETURN_IF_ERROR(count(0, 0));
    c.kind = TelloCommand::Kind::kRead;
  } else if (n == "up" || n == "down" || n == "left" || n == "right" || n == "forward" ||
             n == "back") {
    HM_RETURN_IF_ERROR(count(1, 1));
    HM_RETURN_IF_ERROR(ints(0, 1, 20, 500));
  } else if (n == "cw" || n == "ccw") {
    HM_RETURN_IF_ERROR(count(1, 1));
    HM_RETURN_IF_ERROR(ints(0, 1, 1, 3600));
  } else if (n == "flip") {
    HM_RETURN_IF_ERROR(count(1, 1));
    if (c.words[0] != "l" && c.words[0] != "r" && c.words[0] != "f" && c.words[0] != "b")
      return InvalidArgumentError(
          fmt::format("Tello command '{}': flip takes l, r, f or b", Shown(body)));
  } else if (n == "go") {
    HM_RETURN_IF_ERROR(count(4, 5));
    HM_RETURN_IF_ERROR(ints(0, 3, -500, 500));
    HM_RETURN_IF_ERROR(ints(3, 1, 10, 100));
    if (std::all_of(c.values.begin(), c.values.begin() + 3,
                    [](int v) { return v >= -20 && v <= 20; }))
      return InvalidArgumentError(fmt::format(
          "Tello command '{}': x, y and z may not all be within [-20, 20]", Shown(body)));
  } else if (n == "curve") {
    HM_RETURN_IF_ERROR(count(7, 8));
    HM_RETURN_IF_ERROR(ints(0, 6, -500, 500));
    HM_RETURN_IF_ERROR(ints(6, 1, 10, 60));
  } else if (n == "speed") {
    HM_RETURN_IF_ERROR(count(1, 1));
    HM_RETURN_IF_ERROR(ints(0, 1, 10, 100));
    c.kind = TelloCommand::Kind::kSet;
  } else if (n == "rc") {
    HM_RETURN_IF_ERROR(count(4, 4));
    HM_RETURN_IF_ERROR(ints(0, 4, -100, 100));
    c.kind = TelloCommand::Kind::kSet;
  } else if (n == "wifi" || n == "ap") {
    HM_RETURN_IF_ERROR(count(2, 2));
    c.kind = TelloCommand::Kind::kSet;
  } else if (n == "port") {
    HM_RETURN_IF_ERROR(count(2, 2));
    HM_RETURN_IF_ERROR(ints(0, 2, 1025, 65535));
    c.kind = TelloCommand::Kind::kSet;
  } else if (n == "mdirection") {
    HM_RETURN_IF_ERROR(count(1, 1));
    HM_RETURN_IF_ERROR(ints(0, 1, 0, 2));
    c.kind = TelloCommand::Kind::kSet;
  } else if (n == "setfps" || n == "setresolution") {
    HM_RETURN_IF_ERROR(count(1, 1));
    const bool ok = n == "setfps"
                        ? (c.words[0] == "low" || c.words[0] == "middle" || c.words[0] == "high")
                        : (c.words[0] == "low" || c.words[0] == "high");
    if (!ok) return InvalidArgumentError(fmt::format("Tello command '{}': bad value", Shown(body)));
    c.kind = TelloCommand::Kind::kSet;
  } else if (n == "setbitrate") {
    HM_RETURN_IF_ERROR(count(1, 1));
    HM_RETURN_IF_ERROR(ints(0, 1, 0, 5));
    c.kind = TelloCommand::Kind::kSet;
  } else if (n == "downvision") {
    HM_RETURN_IF_ERROR(count(1, 1));
    HM_RETURN_IF_ERROR(ints(0, 1, 0, 1));
    c.kind = TelloCommand::Kind::kSet;
  } else {
    return NotFoundError(fmt::format("Tello command: unknown command '{}'", Shown(n)));
  }
  return c;
}

std::string TelloRcCommand(int roll, int pitch, int throttle, int yaw) {
  const auto clamp = [](int v) { return std::clamp(v, -100, 100); };
  return fmt::format("rc {} {} {} {}", clamp(roll), clamp(pitch), clamp(throttle), clamp(yaw));
}

}  // namespace hybridmap::drone
