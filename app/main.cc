// cnnslam: real-time dense monocular SLAM with learned depth. One program, several subcommands.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "cnnslam/util/error.h"
#include "cnnslam/util/status_line.h"
#include "commands.h"

int main(int argc, char** argv) {
  cnnslam::util::installStatusAwareLogger();  // log lines and the progress bar share the terminal
  CLI::App app{"cnnslam: dense monocular SLAM with CNN depth prediction (CNN-SLAM, CVPR 2017)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("cnnslam 0.1.0"));
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
      ->capture_default_str();
  std::string model_dir;
  app.add_option("--model-dir", model_dir, "Folder searched first for the networks' weights (as $CNNSLAM_MODELS)");
  // Global options anywhere on the line: `cnnslam run ... --log-level warn` as well as before the subcommand.
  app.fallthrough();
  app.parse_complete_callback([&] {
    spdlog::set_level(spdlog::level::from_str(log_level));
    if (!model_dir.empty()) ::setenv("CNNSLAM_MODELS", model_dir.c_str(), 1);
  });

  cnnslam::app::registerSynth(app);
  cnnslam::app::registerEval(app);
  cnnslam::app::registerInfo(app);
  cnnslam::app::registerRun(app);
  cnnslam::app::registerDemo(app);
  cnnslam::app::registerPredict(app);
  cnnslam::app::registerView(app);
  cnnslam::app::registerConfig(app);
  cnnslam::app::registerModels(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const cnnslam::Error& e) {
    std::fprintf(stderr, "cnnslam: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cnnslam: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
