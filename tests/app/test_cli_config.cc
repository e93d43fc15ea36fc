// `cnnslam config --dump` and `cnnslam run --config`: the dump, given back, runs the same as the defaults;
// options override the file; run.json's "config" repeats the run; a bad file is one clear error line.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "test_support.h"

namespace cnnslam {
namespace {
namespace fs = std::filesystem;
using test::runCli;
using test::TempDir;

std::string readText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(CliConfig, TheDumpAndRunJsonRepeatARun) {
  TempDir dir("cnnslam_config");
  const std::string seq = (dir / "seq").string();
  ASSERT_EQ(runCli("synth --quiet --frames 40 --width 320 --height 240 --seed 4 --out " + seq).exit_code, 0);
  const auto dump = runCli("config --dump");
  ASSERT_EQ(dump.exit_code, 0) << dump.output;
  EXPECT_NE(dump.output.find("processing:\n  width: 320"), std::string::npos) << dump.output;
  std::ofstream(dir / "dump.yaml") << dump.output;
  const std::string common = "run --no-progress --depth-source simulated --sequential --dataset " + seq;
  ASSERT_EQ(runCli(common + " --out " + (dir / "a").string()).exit_code, 0);
  // The dump as it is, the CLI's options over it.
  ASSERT_EQ(runCli(common + " --config " + (dir / "dump.yaml").string() + " --out " + (dir / "b").string()).exit_code, 0);
  EXPECT_EQ(readText(dir / "a" / "trajectory.txt"), readText(dir / "b" / "trajectory.txt"));
  // run.json holds the whole configuration used (the options' values included): given back (JSON is YAML),
  // it repeats the run with no option at all.
  const nlohmann::json run = nlohmann::json::parse(readText(dir / "a" / "run.json"));
  ASSERT_TRUE(run.contains("config"));
  EXPECT_EQ(run["config"]["depth_source"], "simulated");
  EXPECT_EQ(run["config"]["sequential"], true);
  std::ofstream(dir / "from_run.yaml") << run["config"].dump(2);
  ASSERT_EQ(runCli("run --no-progress --dataset " + seq + " --config " + (dir / "from_run.yaml").string() +
                   " --out " + (dir / "c").string())
                .exit_code,
            0);
  EXPECT_EQ(readText(dir / "a" / "trajectory.txt"), readText(dir / "c" / "trajectory.txt"));
  // A file's value is used where no option says otherwise; an option overrides it.
  std::ofstream(dir / "small.yaml") << "depth_source: simulated\nsequential: true\nkeyframes:\n  max_rotation_deg: 3.0\n";
  ASSERT_EQ(runCli("run --no-progress --dataset " + seq + " --config " + (dir / "small.yaml").string() +
                   " --kf-translation 0.05 --set keyframes.min_overlap=0.6 --out " + (dir / "d").string())
                .exit_code,
            0);
  const nlohmann::json d = nlohmann::json::parse(readText(dir / "d" / "run.json"));
  EXPECT_EQ(d["config"]["keyframes"]["max_rotation_deg"], 3.0);
  EXPECT_EQ(d["config"]["keyframes"]["max_relative_translation"], 0.05);
  EXPECT_EQ(d["config"]["keyframes"]["min_overlap"], 0.6);  // --set: any key
  EXPECT_EQ(d["config"]["depth_source"], "simulated");
}

TEST(CliConfig, AnUnknownKeyIsOneClearError) {
  TempDir dir("cnnslam_config");
  std::ofstream(dir / "bad.yaml") << "graph:\n  bundel: false\n";
  const auto r = runCli("config --config " + (dir / "bad.yaml").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("cnnslam: error: " + (dir / "bad.yaml").string() + ": unknown key 'graph.bundel'"),
            std::string::npos)
      << r.output;
  std::ofstream(dir / "typed.yaml") << "processing:\n  width: wide\n";
  const auto t = runCli("run --dataset " + dir.path().string() + " --out " + (dir / "o").string() + " --config " +
                        (dir / "typed.yaml").string());
  EXPECT_EQ(t.exit_code, 1) << t.output;
  EXPECT_NE(t.output.find("'processing.width' must be an integer, got 'wide'"), std::string::npos) << t.output;
  // The command line's keys are checked as a file's, named by the option that gave them.
  const std::string run = "run --dataset " + dir.path().string() + " --out " + (dir / "o").string();
  const auto set = runCli(run + " --set graph.bundel=false");
  EXPECT_EQ(set.exit_code, 1) << set.output;
  EXPECT_NE(set.output.find("cnnslam: error: --set: unknown key 'graph.bundel'"), std::string::npos) << set.output;
  const auto no_value = runCli(run + " --set graph.bundle");
  EXPECT_EQ(no_value.exit_code, 1) << no_value.output;
  EXPECT_NE(no_value.output.find("is not KEY=VALUE"), std::string::npos) << no_value.output;
  const auto typed_option = runCli(run + " --kf-translation far");
  EXPECT_EQ(typed_option.exit_code, 1) << typed_option.output;
  EXPECT_NE(typed_option.output.find("--kf-translation: key 'keyframes.max_relative_translation' must be a number, "
                                     "got 'far'"),
            std::string::npos)
      << typed_option.output;
}

}  // namespace
}  // namespace cnnslam
