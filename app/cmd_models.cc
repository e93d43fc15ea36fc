// `cnnslam models`: the model cards, where their weights were looked for, what was found (checksummed), and
// their licences; `cnnslam models fetch --from DIR_OR_URL` gets missing weights into the user's cache.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <vector>

#include "cnnslam/cnn/model_card.h"
#include "cnnslam/cnn/model_fetch.h"
#include "cnnslam/util/error.h"
#include "commands.h"

namespace cnnslam::app {
namespace fs = std::filesystem;

void registerModels(CLI::App& root) {
  auto* cmd = root.add_subcommand("models", "List the networks' cards and where their weights are (checksummed); "
                                            "`models fetch --from DIR_OR_URL` gets missing weights");
  auto named = std::make_shared<std::vector<std::string>>();
  cmd->add_option("cards", *named, "Cards to show (default: every card in models/)");
  auto* fetch = cmd->add_subcommand("fetch", "Copy or download the cards' weights into the cache, checking them");
  auto from = std::make_shared<std::string>();
  auto fetch_named = std::make_shared<std::vector<std::string>>();
  fetch->add_option("--from", *from,
                    "A folder holding <folder>/<file> (a copy of ../shared/models) or a mirror URL under which they "
                    "are (http, https, file); default: each card's url");
  fetch->add_option("cards", *fetch_named, "Cards whose weights to get (default: every card in models/)");
  cmd->callback([cmd, named] {
    if (cmd->got_subcommand("fetch")) return;
    std::printf("weights are looked for (first found wins): $CNNSLAM_MODELS or --model-dir, next to the card, "
                "../shared/models/<folder>/, $CNNSLAM_SHARED_DIR/models/<folder>/, the cache %s/<folder>/\n\n",
                cnn::modelCacheDir().string().c_str());
    int missing = 0;
    for (const fs::path& card : cnn::modelCards(*named)) {
      const cnn::WeightsInfo w = cnn::describeWeights(card);
      std::printf("%s (%s)  %s\n  weights: %s", w.name.c_str(), w.task.c_str(), card.string().c_str(), w.weights.c_str());
      if (w.size) std::printf(", %ju bytes", w.size);
      if (!w.sha256.empty()) std::printf(", sha256 %s", w.sha256.c_str());
      std::printf("\n");
      if (w.found) {
        const std::string problem = cnn::checkWeights(w.sha256, w.size, *w.found);
        std::printf("  found: %s (%s)\n", w.found->string().c_str(),
                    problem.empty() ? (w.sha256.empty() ? "no checksum in the card" : "checksum ok")
                                    : ("WRONG FILE: " + problem).c_str());
        missing += !problem.empty();
      } else {
        ++missing;
        std::printf("  NOT FOUND; looked in:\n");
        for (const auto& p : w.searched) std::printf("    %s\n", p.string().c_str());
        std::printf("  get it: cnnslam models fetch --from DIR_OR_URL %s\n", card.filename().string().c_str());
      }
      if (!w.origin.empty()) std::printf("  origin: %s\n", w.origin.c_str());
      if (!w.licence.empty()) std::printf("  licence: %s\n", w.licence.c_str());
      std::printf("\n");
    }
    if (missing) throw Error(std::to_string(missing) + " card(s) without usable weights (see above)");
  });
  fetch->callback([from, fetch_named] {
    int failed = 0;
    for (const fs::path& card : cnn::modelCards(*fetch_named)) {
      const cnn::WeightsInfo w = cnn::describeWeights(card);
      if (w.found && cnn::checkWeights(w.sha256, w.size, *w.found).empty()) {
        std::printf("%s: already there: %s\n", w.name.c_str(), w.found->string().c_str());
        continue;
      }
      try {
        const fs::path got = cnn::fetchWeights(w, *from);
        std::printf("%s: fetched into %s (checksum ok)\n", w.name.c_str(), got.string().c_str());
      } catch (const Error& e) {
        ++failed;
        std::fprintf(stderr, "cnnslam: error: %s\n", e.what());
      }
    }
    if (failed) throw Error(std::to_string(failed) + " card(s) could not get their weights");
  });
}

}  // namespace cnnslam::app
