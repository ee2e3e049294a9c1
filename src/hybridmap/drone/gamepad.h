#pragma once
/// Flying with a gamepad, through SDL2's game-controller API (any controller SDL knows: Xbox,
/// PlayStation, Switch, most USB pads). Mode 2 sticks, as a radio transmitter:
///   left stick: yaw (x) and up/down (y);   right stick: left/right (x) and forward/back (y)
///   A take off   B land   X training   Y metric   Start end the flight   Back EMERGENCY
/// The sticks go out as `rc` at 20 Hz, with a dead zone of 5 % (the original client's).

#include <array>
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "hybridmap/core/status.h"

namespace hybridmap::drone {

/// The `rc` command of the sticks, each axis in [-1, 1] (SDL's y axes point down):
/// left x, left y, right x, right y. Within `dead_zone` of the centre an axis is 0.
std::string GamepadRc(const std::array<double, 4>& axes, double dead_zone = 0.05);

class GamepadControl {
 public:
  /// Opens the first game controller SDL finds and posts its actions. NotFound when there is
  /// none, FailedPrecondition when SDL cannot start.
  static StatusOr<std::unique_ptr<GamepadControl>> Start(
      std::function<void(const std::string&)> post);
  ~GamepadControl();
  static std::string Help();
  std::string name() const { return name_; }

 private:
  GamepadControl() = default;
  void Loop();
  std::function<void(const std::string&)> post_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  void* controller_ = nullptr;  // SDL_GameController
  std::string name_;
};

}  // namespace hybridmap::drone
