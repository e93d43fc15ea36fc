#pragma once
// SystemConfig in a file: `cnnslam config --dump` prints it as YAML with its defaults, `cnnslam run --config
// FILE.yaml` reads it (command-line options then override it), and run.json echoes it whole, so that any
// run can be repeated from its run.json. Keys are grouped as in the dump; an unknown key or a value of the
// wrong type is an error naming the key and the file.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "cnnslam/system/system.h"

namespace cnnslam::system {

// The whole configuration as YAML (a comment line first), and as JSON (for run.json).
std::string configToYaml(const SystemConfig& config);
nlohmann::json configToJson(const SystemConfig& config);
// Reads `path` over `config` (keys it does not name keep their values). Throws cnnslam::Error naming the
// file and the key.
void loadConfigYaml(const std::filesystem::path& path, SystemConfig& config);
// The same from YAML text or from JSON (a dict from Python, a run.json's "config"); `source` names it in errors.
void applyConfigYaml(const std::string& yaml_text, SystemConfig& config, const std::string& source);
void applyConfigJson(const nlohmann::json& j, SystemConfig& config, const std::string& source);
// One dotted key from text (a YAML scalar: "0.1", "false", "models/x.yaml"), checked as a file's would be;
// and "KEY=VALUE" (the command line's --set). `source` names it in errors.
void setConfigValue(SystemConfig& config, const std::string& key, const std::string& value, const std::string& source);
void setConfigAssignment(SystemConfig& config, const std::string& assignment, const std::string& source);
// A key's value as the dump writes it. Throws cnnslam::Error for an unknown key.
std::string configValueText(const SystemConfig& config, const std::string& key);
// A key's type as a command line's help names it: TEXT, INT, FLOAT or BOOL. Throws for an unknown key.
std::string configValueType(const std::string& key);

}  // namespace cnnslam::system
