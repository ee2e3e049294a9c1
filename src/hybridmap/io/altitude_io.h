#pragma once
/// Altitude samples in files, for a monocular tracker's metric scale: a drone's height above
/// the floor (the Tello's time-of-flight sensor, a barometer) over time.
///
/// Layouts: CSV or whitespace-separated text, "t height_m" per line ('#' comments, an optional
/// header line of words); or JSON, an array of {"t": s, "height_m": m} (or an object with such
/// an array under "samples"). Errors name the file and the line or the entry.

#include <filesystem>
#include <optional>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap {

struct AltitudeSample {
  double t = 0;         // seconds, the frames' clock
  double height_m = 0;  // above the floor
};

/// Reads a file of altitude samples, sorted by time. Times must increase strictly.
StatusOr<std::vector<AltitudeSample>> ReadAltitudeFile(const std::filesystem::path& path);

/// The height at time t, linear between samples; nullopt outside the samples' span or across a
/// gap longer than `max_gap_s`.
std::optional<double> AltitudeAt(const std::vector<AltitudeSample>& samples, double t,
                                 double max_gap_s = 0.5);

}  // namespace hybridmap
