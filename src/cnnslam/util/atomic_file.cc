#include "cnnslam/util/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::util {
namespace fs = std::filesystem;

namespace {
void checkParent(const fs::path& path) {
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) throw Error(path, "output folder " + parent.string() + " does not exist");
}
}  // namespace

fs::path temporarySibling(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  fs::path tmp = path;
  // Keep the extension last so image encoders still recognise it.
  tmp.replace_filename("." + path.stem().string() + ".tmp" + std::to_string(::getpid()) + "_" +
                       std::to_string(counter++) + path.extension().string());
  return tmp;
}

void commitTemporary(const fs::path& tmp, const fs::path& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;  // the rename's error is the one to report
    fs::remove(tmp, ignored);
    throw Error(path, "cannot move the finished file into place: " + ec.message());
  }
}

void writeFileAtomic(const fs::path& path, const std::function<void(std::ostream&)>& write) {
  checkParent(path);
  const fs::path tmp = temporarySibling(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(path, "cannot open for writing (read-only folder?)");
    try {
      write(out);
    } catch (...) {
      out.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw;
    }
    out.flush();
    if (!out) {
      out.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw Error(path, "write failed (disk full?)");
    }
  }
  commitTemporary(tmp, path);
}

void writeTextAtomic(const fs::path& path, const std::string& text) {
  writeFileAtomic(path, [&](std::ostream& out) { out << text; });
}

void writeImageAtomic(const fs::path& path, const cv::Mat& image) {
  checkParent(path);
  if (image.empty()) throw Error(path, "refusing to write an empty image");
  const fs::path tmp = temporarySibling(path);
  bool ok = false;
  try {
    // PNG at zlib level 1 rather than OpenCV's 3: the maps are written while the run goes on, and level 3
    // took 6% of a 7-Scenes run's CPU (libz and libpng) for files a few percent smaller.
    std::vector<int> params;
    if (path.extension() == ".png") params = {cv::IMWRITE_PNG_COMPRESSION, 1};
    ok = cv::imwrite(tmp.string(), image, params);
  } catch (const cv::Exception& e) {
    ok = false;
  }
  if (!ok) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw Error(path, "cannot write image (unsupported format for this image type, or folder not writable)");
  }
  commitTemporary(tmp, path);
}

void copyFileAtomic(const fs::path& from, const fs::path& to) {
  checkParent(to);
  const fs::path tmp = temporarySibling(to);
  std::error_code ec;
  fs::copy_file(from, tmp, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw Error(to, "cannot copy " + from.string() + " here: " + ec.message());
  }
  commitTemporary(tmp, to);
}

bool isTempFileName(const std::string& name) {
  // "." stem ".tmp" digits "_" digits [extension]
  if (name.size() < 8 || name[0] != '.') return false;
  const size_t at = name.rfind(".tmp");
  if (at == std::string::npos || at == 0) return false;
  size_t i = at + 4;
  const auto digits = [&] {
    const size_t from = i;
    while (i < name.size() && std::isdigit(static_cast<unsigned char>(name[i]))) ++i;
    return i > from;
  };
  if (!digits() || i >= name.size() || name[i] != '_') return false;
  ++i;
  if (!digits()) return false;
  return i == name.size() || name[i] == '.';
}

int removeTempFiles(const fs::path& dir) {
  int removed = 0;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return 0;
  for (auto it = fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (!it->is_regular_file(ec) || !isTempFileName(it->path().filename().string())) continue;
    std::error_code rm;
    if (fs::remove(it->path(), rm)) ++removed;
  }
  return removed;
}

std::string readTextFile(const fs::path& path, const std::string& what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(path, what + " does not exist");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, "cannot read the " + what);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void requireDirectory(const fs::path& dir, const std::string& what) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw Error(dir, what + " does not exist");
  if (!fs::is_directory(dir, ec)) throw Error(dir, what + " is not a folder");
}

void requireOutputFile(const fs::path& file) {
  checkParent(file);
  std::error_code ec;
  if (fs::is_directory(file, ec)) throw Error(file, "is a folder, expected a file name");
}

fs::path createTemporaryFolder(const std::string& prefix) {
  std::error_code ec;
  const fs::path base = fs::temp_directory_path(ec);
  if (ec) throw Error("no temporary folder: " + ec.message());
  std::string name = (base / (prefix + "XXXXXX")).string();
  if (!::mkdtemp(name.data()))
    throw Error(base, "cannot create a temporary folder: " + std::string(std::strerror(errno)));
  return name;
}

}  // namespace cnnslam::util
