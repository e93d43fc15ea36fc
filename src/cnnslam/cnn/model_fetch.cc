#include "cnnslam/cnn/model_fetch.h"

#include <sys/wait.h>
#include <unistd.h>

#include <vector>

#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::cnn {
namespace fs = std::filesystem;

namespace {
bool isUrl(const std::string& s) {
  return s.rfind("http://", 0) == 0 || s.rfind("https://", 0) == 0 || s.rfind("file://", 0) == 0;
}

// curl, run directly (no shell): its exit status, or -1 when it could not be started.
int curl(const std::string& url, const fs::path& to) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    ::execlp("curl", "curl", "-fsSL", "--retry", "2", "-o", to.c_str(), url.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}
}  // namespace

fs::path fetchWeights(const WeightsInfo& info, const std::string& from_arg) {
  const std::string from = from_arg.empty() ? info.url : from_arg;
  if (from.empty())
    throw Error(info.card_path, "its weights '" + info.weights + "' have no url in the card: name a folder or a "
                                "mirror with --from");
  const fs::path name = fs::path(info.weights).filename();
  const fs::path dir = modelCacheDir() / info.folder;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw Error(dir, "cannot create the model cache folder");
  const fs::path target = dir / name;
  // Checked before it replaces anything: a wrong or partial file never lands under the weights' name.
  const fs::path tmp = util::temporarySibling(target);
  std::vector<std::string> tried;
  bool got = false;
  if (isUrl(from)) {
    // A mirror laid out as ../shared/models: <url>/<folder>/<file>; a card's own url names the file itself.
    const std::string url = from_arg.empty() ? from : from + (from.back() == '/' ? "" : "/") + info.folder + "/" +
                                                          name.string();
    tried.push_back(url);
    const int status = curl(url, tmp);
    if (status == 0) got = true;
    else tried.back() += status == 127 || status < 0 ? " (curl not found)" : " (curl exit " + std::to_string(status) + ")";
  } else {
    for (const fs::path& c : {fs::path(from) / info.folder / name, fs::path(from) / name}) {
      tried.push_back(c.string());
      if (!fs::is_regular_file(c, ec)) continue;
      fs::copy_file(c, tmp, fs::copy_options::overwrite_existing, ec);
      if (ec) {
        tried.back() += " (" + ec.message() + ")";
        continue;
      }
      got = true;
      break;
    }
  }
  std::string list;
  for (const auto& t : tried) list += (list.empty() ? "" : ", ") + t;
  if (!got) {
    fs::remove(tmp, ec);
    throw Error(info.card_path, "weights '" + name.string() + "' not found at " + list);
  }
  if (const std::string problem = checkWeights(info.sha256, info.size, tmp); !problem.empty()) {
    fs::remove(tmp, ec);
    throw Error(info.card_path, "the weights fetched from " + list + " are not the card's: " + problem);
  }
  util::commitTemporary(tmp, target);
  return target;
}

}  // namespace cnnslam::cnn
