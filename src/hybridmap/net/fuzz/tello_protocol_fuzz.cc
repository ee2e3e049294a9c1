// libFuzzer target: arbitrary bytes as what a Tello (or anything on its ports) sends the drone
// client, a state string and a command reply, and as what a client sends the emulator, a command.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hybridmap/drone/tello_protocol.h"

namespace drone = hybridmap::drone;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto state = drone::ParseTelloState(text);
  if (state.ok()) {
    // What parses writes back and parses again to the same.
    auto again = drone::ParseTelloState(drone::FormatTelloState(*state));
    if (!again.ok() || again->battery_percent != state->battery_percent ||
        again->tof_cm != state->tof_cm || again->sdk != state->sdk)
      __builtin_trap();
  }
  (void)drone::ParseTelloReply(text);
  (void)drone::ParseTelloCommand(text);
  return 0;
}
