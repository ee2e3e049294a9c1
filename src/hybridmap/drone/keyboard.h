#pragma once
/// Flying from the terminal: single keys (no Enter) become the drone client's actions. The
/// sticks are held while their key repeats and centred 0.4 s after it stops.
///   t take off   g land   space EMERGENCY (motors off)   x end the flight (land, finish)
///   w/s forward/back   a/d left/right   r/f up/down   q/e turn left/right
///   1 training (climb and descend now)   2 metric (end the training)

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "hybridmap/core/status.h"

namespace hybridmap::drone {

/// The action of one key: a command, `rc ...` for a stick key (at `stick` of 100), or nothing.
std::optional<std::string> KeyAction(char key, int stick = 50);

class KeyboardControl {
 public:
  /// Puts the terminal on standard input in raw mode (restored by the destructor) and posts
  /// each key's action. FailedPrecondition when standard input is not a terminal.
  static StatusOr<std::unique_ptr<KeyboardControl>> Start(
      std::function<void(const std::string&)> post);
  ~KeyboardControl();
  static std::string Help();

 private:
  KeyboardControl() = default;
  void Loop();
  std::function<void(const std::string&)> post_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  struct Saved;
  std::unique_ptr<Saved> saved_;
};

}  // namespace hybridmap::drone
