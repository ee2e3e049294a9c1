#include "hybridmap/io/altitude_io.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "hybridmap/io/json_io.h"
#include "hybridmap/io/text_util.h"
#include "hybridmap/io/trajectory_io.h"

namespace hybridmap {

namespace {

using io_internal::ParseDouble;
using io_internal::Quoted;

Status CheckSorted(const std::vector<AltitudeSample>& samples, const std::filesystem::path& path) {
  if (samples.empty()) return DataLossError(Quoted(path) + " has no altitude samples");
  for (size_t i = 1; i < samples.size(); ++i) {
    if (!(samples[i].t > samples[i - 1].t)) {
      return InvalidArgumentError(
          fmt::format("{}: sample {} at t = {} s is not after the one before (t = {} s)",
                      Quoted(path), i, samples[i].t, samples[i - 1].t));
    }
  }
  return Status::Ok();
}

StatusOr<std::vector<AltitudeSample>> ReadJson(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const nlohmann::json j, ReadJsonFile(path));
  const nlohmann::json& list = j.is_object() && j.contains("samples") ? j.at("samples") : j;
  if (!list.is_array())
    return InvalidArgumentError(Quoted(path) + ": expected an array of {\"t\", \"height_m\"}");
  std::vector<AltitudeSample> samples;
  for (size_t i = 0; i < list.size(); ++i) {
    const nlohmann::json& e = list[i];
    if (!e.is_object() || !e.contains("t") || !e.contains("height_m") || !e["t"].is_number() ||
        !e["height_m"].is_number()) {
      return InvalidArgumentError(fmt::format(
          "{}: entry {} must be {{\"t\": seconds, \"height_m\": metres}}", Quoted(path), i));
    }
    samples.push_back({e["t"].get<double>(), e["height_m"].get<double>()});
    if (!std::isfinite(samples.back().t) || !std::isfinite(samples.back().height_m))
      return InvalidArgumentError(fmt::format("{}: entry {} is not finite", Quoted(path), i));
  }
  return samples;
}

}  // namespace

StatusOr<std::vector<AltitudeSample>> ReadAltitudeFile(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(std::string text, io_internal::ReadTextFile(path));
  std::vector<AltitudeSample> samples;
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && (text[first] == '[' || text[first] == '{')) {
    HM_ASSIGN_OR_RETURN(samples, ReadJson(path));
  } else {
    std::replace(text.begin(), text.end(), ',', ' ');
    bool first_line = true;
    for (const auto& [line, tokens] : io_internal::DataLines(text)) {
      double t = 0, h = 0;
      const bool numbers = tokens.size() >= 2 && ParseDouble(tokens[0], &t) &&
                           ParseDouble(tokens[1], &h) && std::isfinite(t) && std::isfinite(h);
      if (!numbers) {
        if (first_line) {  // a header ("t,height_m")
          first_line = false;
          continue;
        }
        return DataLossError(
            fmt::format("{}:{}: expected 't height_m' (two numbers)", path.string(), line));
      }
      first_line = false;
      samples.push_back({t, h});
    }
  }
  HM_RETURN_IF_ERROR(CheckSorted(samples, path));
  return samples;
}

std::optional<double> AltitudeAt(const std::vector<AltitudeSample>& samples, double t,
                                 double max_gap_s) {
  if (samples.empty() || t < samples.front().t || t > samples.back().t) return std::nullopt;
  const auto after =
      std::lower_bound(samples.begin(), samples.end(), t,
                       [](const AltitudeSample& s, double time) { return s.t < time; });
  if (after->t == t) return after->height_m;
  const AltitudeSample& b = *after;
  const AltitudeSample& a = *(after - 1);
  if (b.t - a.t > max_gap_s) return std::nullopt;
  const double s = (t - a.t) / (b.t - a.t);
  return (1 - s) * a.height_m + s * b.height_m;
}

}  // namespace hybridmap
