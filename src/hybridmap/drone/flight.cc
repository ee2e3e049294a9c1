#include "hybridmap/drone/flight.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>

#include "hybridmap/drone/tello_protocol.h"

namespace hybridmap::drone {

std::string_view FlightPhaseName(FlightPhase phase) {
  switch (phase) {
    case FlightPhase::kInitial:
      return "initial";
    case FlightPhase::kTraining:
      return "training";
    case FlightPhase::kMetric:
      return "metric";
  }
  return "?";
}

Status MetricTrainerOptions::Validate() const {
  if (!(min_climb_m >= 0 && min_climb_m < 10))
    return InvalidArgumentError(fmt::format("min_climb_m {} is outside [0, 10)", min_climb_m));
  if (training_legs < 0 || training_legs > 10)
    return InvalidArgumentError(fmt::format("training_legs {} is outside [0, 10]", training_legs));
  if (min_samples < 5)
    return InvalidArgumentError(fmt::format("min_samples {} is below 5", min_samples));
  if (refit_every < 1) return InvalidArgumentError("refit_every must be >= 1");
  if (drift != "floor" && drift != "none")
    return InvalidArgumentError(fmt::format("drift '{}' is not floor or none", drift));
  if (!(height_pull >= 0 && height_pull <= 1))
    return InvalidArgumentError("height_pull must be in [0, 1]");
  HM_RETURN_IF_ERROR(floor.Validate());
  return Status::Ok();
}

void MetricTrainer::StartTraining() {
  if (phase_ == FlightPhase::kInitial) phase_ = FlightPhase::kTraining;
}

std::string MetricTrainer::Missing() const {
  if (samples() < options_.min_samples)
    return fmt::format("{} of {} altitude samples", samples(), options_.min_samples);
  if (climb_m() < options_.min_climb_m)
    return fmt::format("a climb of {:.2f} of {:.2f} m", climb_m(), options_.min_climb_m);
  if (legs_ < options_.training_legs)
    return fmt::format("{} of {} vertical legs of {:.2f} m (up, then down) in the training", legs_,
                       options_.training_legs, options_.min_climb_m);
  if (!fit_) return "no fit yet";
  if (!fit_->determined) return fit_->why.empty() ? "the scale is not determined" : fit_->why;
  return "";
}

Status MetricTrainer::FinishTraining() {
  if (phase_ != FlightPhase::kTraining)
    return FailedPreconditionError(
        fmt::format("the flight is in its {} phase, not training", FlightPhaseName(phase_)));
  Refit();
  const std::string missing = Missing();
  if (!missing.empty())
    return FailedPreconditionError("the metric scale is not known yet: " + missing);
  phase_ = FlightPhase::kMetric;
  return Status::Ok();
}

void MetricTrainer::Refit() {
  if (static_cast<int>(positions_.size()) < 5) return;
  StatusOr<tracking::AltitudeFit> f = tracking::FitAltitude(positions_, altitudes_, options_.fit);
  if (f.ok()) fit_ = *f;
}

bool MetricTrainer::Observe(const Eigen::Vector3d& tracker_position,
                            std::optional<double> altitude_m) {
  if (phase_ == FlightPhase::kMetric || !altitude_m || !std::isfinite(*altitude_m) ||
      !tracker_position.allFinite())
    return false;
  positions_.push_back(tracker_position);
  altitudes_.push_back(*altitude_m);
  min_altitude_ = std::min(min_altitude_, *altitude_m);
  max_altitude_ = std::max(max_altitude_, *altitude_m);
  if (phase_ == FlightPhase::kTraining) {
    const double h = *altitude_m;
    if (!leg_started_) {
      leg_started_ = true;
      leg_anchor_ = h;
    } else if (leg_direction_ == 0) {
      if (std::abs(h - leg_anchor_) >= options_.min_climb_m) {
        leg_direction_ = h > leg_anchor_ ? 1 : -1;
        legs_ = 1;
        leg_anchor_ = h;
      }
    } else {
      // leg_anchor_ follows the extreme of the current leg; turning back by min_climb_m makes
      // the next.
      if (leg_direction_ * (h - leg_anchor_) > 0) leg_anchor_ = h;
      if (leg_direction_ * (leg_anchor_ - h) >= options_.min_climb_m) {
        leg_direction_ = -leg_direction_;
        ++legs_;
        leg_anchor_ = h;
      }
    }
  }
  if (positions_.size() % static_cast<size_t>(options_.refit_every) == 0) Refit();
  if (phase_ == FlightPhase::kTraining && options_.auto_metric && fit_ && fit_->determined &&
      Missing().empty()) {
    phase_ = FlightPhase::kMetric;
    return true;
  }
  return false;
}

std::optional<Rigid3d> MetricTrainer::ToWorld(const Rigid3d& tracker_pose) const {
  if (phase_ != FlightPhase::kMetric || !fit_ || !fit_->determined) return std::nullopt;
  const Rigid3d rotation = fit_->WorldRotation();
  return Rigid3d(rotation.rotation() * tracker_pose.rotation(),
                 fit_->ToWorld(tracker_pose.translation()));
}

std::optional<Rigid3d> MetricTrainer::Follow(double t, const Rigid3d& tracker_pose,
                                             const std::vector<Eigen::Vector3d>* keyframe_points,
                                             std::optional<double> altitude_m) {
  if (phase_ != FlightPhase::kMetric || !fit_ || !fit_->determined) return std::nullopt;
  const Rigid3d rotation = fit_->WorldRotation();
  const Eigen::Vector3d tracker = tracker_pose.translation();
  if (!last_world_ || options_.drift == "none") {
    // The first metric pose (or no drift followed): the fit's.
    if (options_.drift == "floor" && !drift_)
      drift_.emplace(t, fit_->scale, fit_->scale_sigma, fit_->up, options_.floor);
    last_tracker_ = tracker;
    last_world_ = fit_->ToWorld(tracker);
    last_scale_ = fit_->scale;
    return Rigid3d(rotation.rotation() * tracker_pose.rotation(), *last_world_);
  }
  if (keyframe_points != nullptr && !keyframe_points->empty() && altitude_m)
    drift_->AddKeyframe(t, tracker, *keyframe_points, *altitude_m);
  const double scale = drift_->Current();
  Eigen::Vector3d world =
      *last_world_ + 0.5 * (last_scale_ + scale) * (rotation * (tracker - *last_tracker_));
  // The height cannot drift away: the altitude measures it (its glitches left out).
  if (altitude_m && std::abs(*altitude_m - world.z()) < options_.height_gate_m)
    world.z() += options_.height_pull * (*altitude_m - world.z());
  last_tracker_ = tracker;
  last_world_ = world;
  last_scale_ = scale;
  return Rigid3d(rotation.rotation() * tracker_pose.rotation(), world);
}

std::optional<double> MetricTrainer::CurrentScale() const {
  if (drift_) return drift_->Current();
  if (fit_) return fit_->scale;
  return std::nullopt;
}

int MetricTrainer::floors() const {
  return drift_ ? static_cast<int>(drift_->observations().size()) : 0;
}

StatusOr<std::vector<ScriptStep>> ParseFlightScript(std::string_view text,
                                                    const std::string& name) {
  std::vector<ScriptStep> steps;
  int line_number = 0;
  double last = 0;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t end = std::min(text.find('\n', start), text.size());
    std::string line(text.substr(start, end - start));
    start = end + 1;
    ++line_number;
    if (const size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
    size_t at = 0;
    while (at < line.size() && std::isspace(static_cast<unsigned char>(line[at]))) ++at;
    line = line.substr(at);
    if (line.empty()) {
      if (end == text.size()) break;
      continue;
    }
    const size_t space = line.find_first_of(" \t");
    const std::string time_text = line.substr(0, space);
    double t = 0;
    const auto [ptr, ec] =
        std::from_chars(time_text.data(), time_text.data() + time_text.size(), t);
    if (ec != std::errc() || ptr != time_text.data() + time_text.size() || !std::isfinite(t) ||
        t < 0)
      return InvalidArgumentError(
          fmt::format("{} line {}: '{}' does not start with a time in seconds (>= 0)", name,
                      line_number, line));
    if (t < last)
      return InvalidArgumentError(
          fmt::format("{} line {}: time {:g} s comes before the previous line's {:g} s", name,
                      line_number, t, last));
    last = t;
    std::string action = space == std::string::npos ? "" : line.substr(space + 1);
    while (!action.empty() && std::isspace(static_cast<unsigned char>(action.front())))
      action.erase(action.begin());
    if (action.empty())
      return InvalidArgumentError(
          fmt::format("{} line {}: no action after the time", name, line_number));
    if (action != "training" && action != "metric" && action != "end") {
      StatusOr<TelloCommand> c = ParseTelloCommand(action);
      if (!c.ok())
        return InvalidArgumentError(
            fmt::format("{} line {}: {}", name, line_number, c.status().message()));
      if (c->name == "command")
        return InvalidArgumentError(
            fmt::format("{} line {}: 'command' is sent by the client itself when it connects", name,
                        line_number));
    }
    steps.push_back({t, action, line_number});
    if (end == text.size()) break;
  }
  if (steps.empty()) return InvalidArgumentError(name + " holds no action");
  return steps;
}

}  // namespace hybridmap::drone
