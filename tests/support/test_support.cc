#include "test_support.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace cnnslam::test {
namespace fs = std::filesystem;

std::optional<fs::path> sharedDir() {
  const char* env = std::getenv("CNNSLAM_SHARED_DIR");
  fs::path dir = env ? fs::path(env) : fs::path("../shared");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return std::nullopt;
  return fs::canonical(dir, ec);
}

std::optional<fs::path> sharedPath(const std::string& relative) {
  auto dir = sharedDir();
  if (!dir) return std::nullopt;
  fs::path p = *dir / relative;
  std::error_code ec;
  if (!fs::exists(p, ec)) return std::nullopt;
  return p;
}

TempDir::TempDir(const std::string& prefix) {
  static std::atomic<int> counter{0};
  path_ = fs::temp_directory_path() /
          (prefix + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

CommandResult runShell(const std::string& command) {
  CommandResult result;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) throw std::runtime_error("popen failed: " + command);
  std::array<char, 4096> buf{};
  size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) result.output.append(buf.data(), n);
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

std::string cliPath() {
  const char* bin = std::getenv("CNNSLAM_BIN");
  return bin ? bin : CNNSLAM_BIN_DEFAULT;
}

CommandResult runCli(const std::string& args) { return runShell("'" + cliPath() + "' " + args + " </dev/null"); }

}  // namespace cnnslam::test
