#pragma once
// Outputs are written to a temporary sibling and renamed into place, so a failure (or Ctrl-C)
// never leaves a half-written file where a complete one stood.
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

#include <opencv2/core/mat.hpp>

namespace cnnslam::util {

// Calls write(stream) on a temporary file next to `path`, then renames it onto `path`.
// Throws cnnslam::Error naming `path` if the folder is missing, not writable, or a write fails.
void writeFileAtomic(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write);
void writeTextAtomic(const std::filesystem::path& path, const std::string& text);
// cv::imwrite through a temporary file (same extension, so the encoder is chosen by it).
void writeImageAtomic(const std::filesystem::path& path, const cv::Mat& image);
// A copy of `from` at `to`, through a temporary file.
void copyFileAtomic(const std::filesystem::path& from, const std::filesystem::path& to);

// The two halves of the writers above, for a writer that must check its file before it replaces the target
// (a download): a fresh temporary name beside `path`, and the rename onto `path` (the temporary is removed if
// that fails; throws cnnslam::Error naming `path` with the rename's own error).
std::filesystem::path temporarySibling(const std::filesystem::path& path);
void commitTemporary(const std::filesystem::path& tmp, const std::filesystem::path& path);

// The temporary files above are ".<stem>.tmp<pid>_<n><extension>" beside their target: what a killed run
// (or a full disk) leaves. True for such a name.
bool isTempFileName(const std::string& filename);
// Removes the temporary files in `dir` and its sub-folders (not following links); returns how many.
int removeTempFiles(const std::filesystem::path& dir);

// The whole of a file, as text. Throws cnnslam::Error "<path>: <what> does not exist" (or "cannot read the
// <what>").
std::string readTextFile(const std::filesystem::path& path, const std::string& what);

// Throws cnnslam::Error unless `dir` exists and is a directory.
void requireDirectory(const std::filesystem::path& dir, const std::string& what = "output folder");
// Before the work whose result goes to `file`: throws cnnslam::Error naming it unless its folder exists and it
// is not itself a folder, so that a long computation never ends in an output that cannot be written.
void requireOutputFile(const std::filesystem::path& file);
// A new, empty folder of a unique name under the system's temporary folder (mkdtemp): PREFIX followed by six
// random characters. Throws cnnslam::Error when it cannot be made.
std::filesystem::path createTemporaryFolder(const std::string& prefix);

}  // namespace cnnslam::util
