// hybridmap config: the effective config of `run` or `serve`, or the reference of every key.

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "config_reference.h"
#include "hybridmap/core/config.h"
#include "hybridmap/server/mapping_server.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/server/presets.h"

namespace hybridmap {
namespace {

template <typename T>
Status PrintEffective(const std::string& preset, const std::string& file,
                      const std::vector<std::string>& overrides) {
  T config;
  HM_RETURN_IF_ERROR(LoadPresetFileAndOverrides(preset, file, overrides, &config));
  HM_RETURN_IF_ERROR(config.Validate());
  std::fputs(config::ToYamlString(config).c_str(), stdout);
  return Status::Ok();
}

}  // namespace

void AddConfigCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "config",
      "Print the config `run` or `serve` would use (preset, file and overrides applied, "
      "validated), or the reference of every key (docs/config.md)");
  struct Args {
    std::string command = "run";
    std::string preset;
    std::string config_file;
    std::vector<std::string> overrides;
    bool reference = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--for", args->command, "run or serve")
      ->check(CLI::IsMember({"run", "serve"}))
      ->capture_default_str();
  cmd->add_option("--preset", args->preset, "a preset, applied first");
  cmd->add_option("--config,-c", args->config_file, "YAML config file");
  cmd->add_option("--set", args->overrides, "override a config key (repeatable)");
  cmd->add_flag("--reference", args->reference, "print docs/config.md (Markdown) instead");
  cmd->callback([args, exit_code] {
    if (args->reference) {
      std::fputs(ConfigReference().c_str(), stdout);
      *exit_code = 0;
      return;
    }
    const Status s =
        args->command == "run"
            ? PrintEffective<RunConfig>(args->preset, args->config_file, args->overrides)
            : PrintEffective<ServeConfig>(args->preset, args->config_file, args->overrides);
    *exit_code = s.ok() ? 0 : Fail(s);
  });
}

}  // namespace hybridmap
