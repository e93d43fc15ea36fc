// `cnnslam config --dump`: the whole configuration with its defaults (or a file's values over them) as YAML,
// to edit and give to `cnnslam run --config`.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cnnslam/system/system_config.h"
#include "commands.h"

namespace cnnslam::app {

void registerConfig(CLI::App& root) {
  auto* cmd = root.add_subcommand("config", "Print the configuration as YAML (every key, with its default)");
  auto dump = std::make_shared<bool>(false);
  auto file = std::make_shared<std::string>();
  cmd->add_flag("--dump", *dump, "Print it (the only action; kept explicit for scripts)");
  cmd->add_option("--config", *file, "Start from this file's values (checked as run --config checks them)")
      ->check(CLI::ExistingFile);
  auto assignments = std::make_shared<std::vector<std::string>>();
  cmd->add_option("--set", *assignments, "KEY=VALUE over the file's values, as run --set (repeatable)");
  cmd->callback([dump, file, assignments] {
    system::SystemConfig c;
    if (!file->empty()) system::loadConfigYaml(*file, c);
    for (const std::string& a : *assignments) system::setConfigAssignment(c, a, "--set");
    std::fputs(system::configToYaml(c).c_str(), stdout);
  });
}

}  // namespace cnnslam::app
