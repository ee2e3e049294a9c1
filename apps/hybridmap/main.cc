// hybridmap: the command-line program. Each subcommand (commands.h) parses its options and
// calls the library; nothing else happens here.

#include <spdlog/sinks/stdout_color_sinks.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "commands.h"
#include "hybridmap/core/log.h"

namespace hybridmap {

int Fail(const Status& status) {
  std::fprintf(stderr, "hybridmap: error: %s\n", status.ToString().c_str());
  return 1;
}

}  // namespace hybridmap

int main(int argc, char** argv) {
  // Logs go to stderr: stdout carries only what a command prints (the evaluations' JSON).
  spdlog::set_default_logger(spdlog::stderr_color_mt("hybridmap"));
  CLI::App app{"hybridmap: hybrid maps of populated indoor scenes from one moving camera"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str();
  int exit_code = 1;
  hybridmap::AddRunCommand(app, &exit_code);
  hybridmap::AddEvalReconstructionCommand(app, &exit_code);
  hybridmap::AddEvalDepthCommand(app, &exit_code);
  hybridmap::AddEvalMasksCommand(app, &exit_code);
  hybridmap::AddEvalSkeletonsCommand(app, &exit_code);
  hybridmap::AddEvalTrajectoryCommand(app, &exit_code);
  hybridmap::AddTrackCommand(app, &exit_code);
  hybridmap::AddSimCommand(app, &exit_code);
  hybridmap::AddServeCommand(app, &exit_code);
  hybridmap::AddReplayCommand(app, &exit_code);
  hybridmap::AddDetectServeCommand(app, &exit_code);
  hybridmap::AddDetectCommand(app, &exit_code);
  hybridmap::AddDroneCommand(app, &exit_code);
  hybridmap::AddTelloEmulatorCommand(app, &exit_code);
  hybridmap::AddConfigCommand(app, &exit_code);
  app.parse_complete_callback([&] {
    if (hybridmap::Status s = hybridmap::SetLogLevel(log_level); !s.ok()) {
      throw CLI::ValidationError("--log-level", s.message());
    }
  });
  CLI11_PARSE(app, argc, argv);
  return exit_code;
}
