#pragma once
// Helpers shared by the tests: where ../shared is, fresh temporary folders, running the CLI.
#include <filesystem>
#include <optional>
#include <string>

namespace cnnslam::test {

// The project's ../shared folder (from CNNSLAM_SHARED_DIR), or nullopt when it is absent.
std::optional<std::filesystem::path> sharedDir();
// A subpath of ../shared, or nullopt when it is absent.
std::optional<std::filesystem::path> sharedPath(const std::string& relative);

// A new empty folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "cnnslam_test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};
// The cnnslam program: CNNSLAM_BIN, else the build tree's app/cnnslam.
std::string cliPath();
// Runs the cnnslam CLI with the given argument string through the shell.
CommandResult runCli(const std::string& args);
// Runs any shell command, capturing stdout and stderr.
CommandResult runShell(const std::string& command);

}  // namespace cnnslam::test

// Skips the current test with a clear message when ../shared/<rel> is absent.
#define CNNSLAM_REQUIRE_SHARED(var, rel)                                                     \
  auto var##_opt = ::cnnslam::test::sharedPath(rel);                                       \
  if (!var##_opt) GTEST_SKIP() << "../shared/" << (rel) << " is absent: skipping this test"; \
  const std::filesystem::path var = *var##_opt
