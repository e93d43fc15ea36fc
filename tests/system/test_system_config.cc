// SystemConfig in a file: the dump reads back to the same configuration, every key can be set, and an
// unknown key or a value of the wrong type is an error naming the key and where it came from.
#include "cnnslam/system/system_config.h"

#include <gtest/gtest.h>

#include <string>

#include "cnnslam/util/error.h"

using namespace cnnslam;

namespace {

std::string errorOf(const std::string& yaml) {
  system::SystemConfig c;
  try {
    system::applyConfigYaml(yaml, c, "test.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(SystemConfig, TheDumpReadsBackToTheSameConfiguration) {
  system::SystemConfig changed;
  changed.depth_source = "sensor";
  changed.model = "models/other card.yaml";
  changed.sequential = true;
  changed.width = 400;
  changed.bundle = false;
  changed.keyframes.max_rotation_deg = 7.25;
  changed.keyframes.min_overlap = 0.123456789012345;
  // The stages' own settings: floats, doubles, integers and switches.
  changed.odometry.tracker.huber_k = 1.75f;
  changed.odometry.selection.max_depth_jump = 0.07f;
  changed.odometry.recovery.reinit_after_frames = 9;
  changed.odometry.recovery.relocalisation = false;
  changed.graph_tuning.loop_sigma_rotation = 0.123;
  changed.cnn_depth.sigma_p2 = 2e-4;
  for (const system::SystemConfig& c : {system::SystemConfig{}, changed}) {
    system::SystemConfig read;
    system::applyConfigYaml(system::configToYaml(c), read, "dump");
    EXPECT_EQ(system::configToJson(read), system::configToJson(c)) << system::configToYaml(c);
  }
  // The JSON echo (run.json's "config") reads back too.
  system::SystemConfig from_json;
  system::applyConfigJson(system::configToJson(changed), from_json, "run.json");
  EXPECT_EQ(system::configToJson(from_json), system::configToJson(changed));
}

TEST(SystemConfig, TheStagesOwnSettingsAreKeys) {
  system::SystemConfig c;
  system::applyConfigYaml("tracker:\n  huber_k: 2.5\nrecovery:\n  reinit_after_s: 1.5\n  relocalisation: false\n"
                          "graph:\n  bundle_window: 3\ncnn_depth:\n  first_relative_sigma: 0.3\n",
                          c, "test.yaml");
  EXPECT_FLOAT_EQ(c.odometry.tracker.huber_k, 2.5f);
  EXPECT_DOUBLE_EQ(c.odometry.recovery.reinit_after_s, 1.5);
  EXPECT_FALSE(c.odometry.recovery.relocalisation);
  EXPECT_EQ(c.graph_tuning.bundle_window, 3);
  EXPECT_DOUBLE_EQ(c.cnn_depth.first_relative_sigma, 0.3);
  // The dump lists them with their defaults; a float prints as its shortest decimal in run.json too.
  const std::string dump = system::configToYaml(system::SystemConfig{});
  EXPECT_NE(dump.find("tracker:\n  huber_k: 1.5\n"), std::string::npos) << dump;
  EXPECT_NE(dump.find("  min_usable_share: 0.4\n"), std::string::npos) << dump;
  EXPECT_EQ(system::configToJson(system::SystemConfig{})["tracker"]["min_usable_share"].dump(), "0.4");
}

// The command line's help names each key's type from the setting itself, not from how its default prints:
// 1e-05 is a number without a point.
TEST(SystemConfig, EachKeyHasTheTypeOfItsSetting) {
  EXPECT_EQ(system::configValueType("tracker.convergence_eps"), "FLOAT");
  EXPECT_EQ(system::configValueText(system::SystemConfig{}, "tracker.convergence_eps").find('.'), std::string::npos);
  EXPECT_EQ(system::configValueType("processing.width"), "INT");
  EXPECT_EQ(system::configValueType("model"), "TEXT");
  EXPECT_EQ(system::configValueType("graph.loops"), "BOOL");
  EXPECT_THROW(system::configValueType("graph.bundel"), Error);
}

TEST(SystemConfig, KeysNotGivenKeepTheirValues) {
  system::SystemConfig c;
  c.levels = 3;
  system::applyConfigYaml("processing:\n  width: 640\ngraph:\n  loops: false\n", c, "test.yaml");
  EXPECT_EQ(c.width, 640);
  EXPECT_FALSE(c.loops);
  EXPECT_EQ(c.levels, 3);
  EXPECT_EQ(c.height, system::SystemConfig{}.height);
  system::applyConfigYaml("", c, "empty.yaml");  // an empty file: nothing changes
  EXPECT_EQ(c.width, 640);
}

TEST(SystemConfig, AnUnknownOrIllTypedKeyIsAnErrorNamingIt) {
  EXPECT_NE(errorOf("graph:\n  bundel: false\n").find("test.yaml: unknown key 'graph.bundel'"), std::string::npos);
  EXPECT_NE(errorOf("widht: 3\n").find("unknown key 'widht'"), std::string::npos);
  EXPECT_NE(errorOf("processing:\n  width: wide\n").find("key 'processing.width' must be an integer, got 'wide'"),
            std::string::npos);
  EXPECT_NE(errorOf("processing:\n  width: 2.5\n").find("'processing.width' must be an integer"), std::string::npos);
  EXPECT_NE(errorOf("sequential: perhaps\n").find("'sequential' must be true or false"), std::string::npos);
  EXPECT_NE(errorOf("keyframes:\n  min_overlap: .nan\n").find("'keyframes.min_overlap' must be a number"),
            std::string::npos);
  EXPECT_NE(errorOf("model: [a, b]\n").find("'model' must be a string"), std::string::npos);
  EXPECT_NE(errorOf("- a\n- b\n").find("a map of keys to values"), std::string::npos);
  EXPECT_NE(errorOf("graph: {enabled: true\n").find("not valid YAML"), std::string::npos);
  // All or nothing: a bad key leaves the configuration as it was.
  system::SystemConfig c;
  EXPECT_THROW(system::applyConfigYaml("processing:\n  width: 640\n  hieght: 480\n", c, "t"), Error);
  EXPECT_EQ(c.width, system::SystemConfig{}.width);
  // JSON (a Python dict): the same checks.
  EXPECT_THROW(system::applyConfigJson(nlohmann::json{{"processing", {{"width", "640"}}}}, c, "dict"), Error);
  EXPECT_THROW(system::applyConfigJson(nlohmann::json{{"procesing", {{"width", 640}}}}, c, "dict"), Error);
  EXPECT_THROW(system::applyConfigJson(nlohmann::json{{"processing", {{"width", 64.5}}}}, c, "dict"), Error);
}

TEST(SystemConfig, AMissingFileIsAnErrorNamingIt) {
  system::SystemConfig c;
  try {
    system::loadConfigYaml("/nonexistent/cnnslam.yaml", c);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cnnslam.yaml"), std::string::npos) << e.what();
  }
}

}  // namespace
