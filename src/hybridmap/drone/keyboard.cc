#include "hybridmap/drone/keyboard.h"

#include <fmt/format.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>

namespace hybridmap::drone {

std::optional<std::string> KeyAction(char key, int stick) {
  switch (key) {
    case 't':
      return "takeoff";
    case 'g':
      return "land";
    case ' ':
      return "emergency";
    case 'x':
      return "end";
    case '1':
      return "training";
    case '2':
      return "metric";
    case 'w':
      return fmt::format("rc 0 {} 0 0", stick);
    case 's':
      return fmt::format("rc 0 {} 0 0", -stick);
    case 'd':
      return fmt::format("rc {} 0 0 0", stick);
    case 'a':
      return fmt::format("rc {} 0 0 0", -stick);
    case 'r':
      return fmt::format("rc 0 0 {} 0", stick);
    case 'f':
      return fmt::format("rc 0 0 {} 0", -stick);
    case 'e':
      return fmt::format("rc 0 0 0 {}", stick);
    case 'q':
      return fmt::format("rc 0 0 0 {}", -stick);
    default:
      return std::nullopt;
  }
}

std::string KeyboardControl::Help() {
  return "keys: t take off, g land, SPACE emergency stop, x end the flight; w/s forward/back, "
         "a/d left/right, r/f up/down, q/e turn; 1 training, 2 metric";
}

struct KeyboardControl::Saved {
  termios mode;
};

StatusOr<std::unique_ptr<KeyboardControl>> KeyboardControl::Start(
    std::function<void(const std::string&)> post) {
  if (isatty(STDIN_FILENO) == 0) return FailedPreconditionError("standard input is not a terminal");
  auto k = std::unique_ptr<KeyboardControl>(new KeyboardControl());
  k->post_ = std::move(post);
  k->saved_ = std::make_unique<Saved>();
  if (tcgetattr(STDIN_FILENO, &k->saved_->mode) != 0)
    return FailedPreconditionError("cannot read the terminal's mode");
  termios raw = k->saved_->mode;
  raw.c_lflag &= static_cast<tcflag_t>(~(ICANON | ECHO));
  raw.c_cc[VMIN] = 0;
  raw.c_cc[VTIME] = 0;
  if (tcsetattr(STDIN_FILENO, TCSANOW, &raw) != 0)
    return FailedPreconditionError("cannot put the terminal in raw mode");
  k->thread_ = std::thread([p = k.get()] { p->Loop(); });
  return k;
}

KeyboardControl::~KeyboardControl() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (saved_) tcsetattr(STDIN_FILENO, TCSANOW, &saved_->mode);
}

void KeyboardControl::Loop() {
  using Clock = std::chrono::steady_clock;
  std::optional<Clock::time_point> stick_since;
  while (!stop_) {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    if (poll(&p, 1, 50) > 0 && (p.revents & POLLIN)) {
      char c = 0;
      if (read(STDIN_FILENO, &c, 1) == 1) {
        if (const std::optional<std::string> a = KeyAction(c)) {
          post_(*a);
          if (a->rfind("rc ", 0) == 0) stick_since = Clock::now();
        }
      }
    }
    if (stick_since && Clock::now() - *stick_since > std::chrono::milliseconds(400)) {
      post_("rc 0 0 0 0");
      stick_since.reset();
    }
  }
}

}  // namespace hybridmap::drone
