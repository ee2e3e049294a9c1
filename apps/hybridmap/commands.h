#pragma once
// The subcommands of the hybridmap program. Each Add*Command registers one subcommand whose
// callback parses nothing more, calls the library and sets *exit_code (0 ok, 1 error).

#include <CLI/CLI.hpp>

#include "hybridmap/core/status.h"

namespace hybridmap {

/// Prints "hybridmap: error: <status>" to stderr and returns 1.
int Fail(const Status& status);

void AddRunCommand(CLI::App& app, int* exit_code);
void AddEvalReconstructionCommand(CLI::App& app, int* exit_code);
void AddEvalDepthCommand(CLI::App& app, int* exit_code);
void AddEvalMasksCommand(CLI::App& app, int* exit_code);
void AddEvalSkeletonsCommand(CLI::App& app, int* exit_code);
void AddEvalTrajectoryCommand(CLI::App& app, int* exit_code);
void AddTrackCommand(CLI::App& app, int* exit_code);
void AddSimCommand(CLI::App& app, int* exit_code);
void AddServeCommand(CLI::App& app, int* exit_code);
void AddReplayCommand(CLI::App& app, int* exit_code);
void AddDetectServeCommand(CLI::App& app, int* exit_code);
void AddDetectCommand(CLI::App& app, int* exit_code);
void AddDetectCommand(CLI::App& app, int* exit_code);
void AddConfigCommand(CLI::App& app, int* exit_code);
void AddDroneCommand(CLI::App& app, int* exit_code);
void AddTelloEmulatorCommand(CLI::App& app, int* exit_code);

}  // namespace hybridmap
