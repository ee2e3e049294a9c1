#include "hybridmap/drone/gamepad.h"

#include <SDL.h>
#include <fmt/format.h>

#include <chrono>
#include <cmath>

#include "hybridmap/drone/tello_protocol.h"

namespace hybridmap::drone {

namespace {

int Stick(double v, double dead_zone) {
  if (!std::isfinite(v) || std::abs(v) < dead_zone) return 0;
  return static_cast<int>(std::lround(100.0 * std::clamp(v, -1.0, 1.0)));
}

}  // namespace

std::string GamepadRc(const std::array<double, 4>& axes, double dead_zone) {
  // rc: left/right, forward/back, up/down, yaw; SDL's y axes are positive downwards.
  return TelloRcCommand(Stick(axes[2], dead_zone), Stick(-axes[3], dead_zone),
                        Stick(-axes[1], dead_zone), Stick(axes[0], dead_zone));
}

std::string GamepadControl::Help() {
  return "gamepad: left stick yaw and up/down, right stick left/right and forward/back; A take "
         "off, B land, X training, Y metric, Start end the flight, Back EMERGENCY";
}

StatusOr<std::unique_ptr<GamepadControl>> GamepadControl::Start(
    std::function<void(const std::string&)> post) {
  if (SDL_Init(SDL_INIT_GAMECONTROLLER) != 0)
    return FailedPreconditionError(fmt::format("SDL cannot start: {}", SDL_GetError()));
  SDL_GameController* found = nullptr;
  for (int i = 0; i < SDL_NumJoysticks() && found == nullptr; ++i) {
    if (SDL_IsGameController(i)) found = SDL_GameControllerOpen(i);
  }
  if (found == nullptr) {
    SDL_Quit();
    return NotFoundError("no game controller found (SDL sees " +
                         std::to_string(SDL_NumJoysticks()) + " joysticks)");
  }
  auto g = std::unique_ptr<GamepadControl>(new GamepadControl());
  g->post_ = std::move(post);
  g->controller_ = found;
  const char* name = SDL_GameControllerName(found);
  g->name_ = name != nullptr ? name : "game controller";
  g->thread_ = std::thread([p = g.get()] { p->Loop(); });
  return g;
}

GamepadControl::~GamepadControl() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (controller_ != nullptr)
    SDL_GameControllerClose(static_cast<SDL_GameController*>(controller_));
  SDL_Quit();
}

void GamepadControl::Loop() {
  auto* c = static_cast<SDL_GameController*>(controller_);
  const std::pair<SDL_GameControllerButton, const char*> buttons[] = {
      {SDL_CONTROLLER_BUTTON_A, "takeoff"},  {SDL_CONTROLLER_BUTTON_B, "land"},
      {SDL_CONTROLLER_BUTTON_X, "training"}, {SDL_CONTROLLER_BUTTON_Y, "metric"},
      {SDL_CONTROLLER_BUTTON_START, "end"},  {SDL_CONTROLLER_BUTTON_BACK, "emergency"}};
  std::array<bool, 6> was{};
  std::string last_rc;
  while (!stop_) {
    SDL_GameControllerUpdate();
    if (!SDL_GameControllerGetAttached(c)) {
      // A controller that went away leaves the sticks centred: the drone hovers.
      if (last_rc != "rc 0 0 0 0") post_("rc 0 0 0 0");
      last_rc = "rc 0 0 0 0";
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      continue;
    }
    for (size_t i = 0; i < std::size(buttons); ++i) {
      const bool down = SDL_GameControllerGetButton(c, buttons[i].first) != 0;
      if (down && !was[i]) post_(buttons[i].second);
      was[i] = down;
    }
    const auto axis = [c](SDL_GameControllerAxis a) {
      return SDL_GameControllerGetAxis(c, a) / 32767.0;
    };
    const std::string rc =
        GamepadRc({axis(SDL_CONTROLLER_AXIS_LEFTX), axis(SDL_CONTROLLER_AXIS_LEFTY),
                   axis(SDL_CONTROLLER_AXIS_RIGHTX), axis(SDL_CONTROLLER_AXIS_RIGHTY)});
    if (rc != last_rc) post_(rc);  // the client's heartbeat repeats it at 20 Hz
    last_rc = rc;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

}  // namespace hybridmap::drone
