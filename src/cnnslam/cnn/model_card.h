#pragma once
// A model card: one YAML file describing a network (what it expects, what it outputs, where its weights are),
// so a network is swapped by writing a card, not code. The weights are referenced by path, never copied.
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/types.hpp>

namespace cnnslam::cnn {

enum class Task { Depth, Segmentation };
enum class ChannelOrder { Rgb, Bgr };
// What a depth network's output means: metric depth (metres per unit = output_scale, and eq. 5 applies with
// f_tr), inverse depth (depth = output_scale / output), or relative depth (depth ~ output_scale * output, the
// scale being nominal, NOT metric).
enum class DepthOutput { Metric, Inverse, Relative };

struct ModelCard {
  std::filesystem::path card_path;  // the card file (for messages)
  std::string name;
  Task task = Task::Depth;
  std::filesystem::path weights;  // resolved, existing file (checked against weights_sha256 / _size when given)
  std::string weights_sha256;     // as sha256sum prints it; "" = not given
  std::uintmax_t weights_size = 0;  // bytes; 0 = not given
  std::string origin;             // where the weights come from (upstream project, file, conversion)
  // Input: the image is resized to input_width x input_height, converted to `channel_order`, and each channel
  // becomes (value * scale - mean[c]) / std[c], c in the network's channel order, value in 0..255.
  int input_width = 0, input_height = 0;
  ChannelOrder channel_order = ChannelOrder::Rgb;
  double scale = 1.0;
  std::array<double, 3> mean{0, 0, 0};
  std::array<double, 3> std{1, 1, 1};
  // Output tensor 1 x output_channels x output_height x output_width (checked on the first run).
  int output_width = 0, output_height = 0, output_channels = 1;
  DepthOutput output_kind = DepthOutput::Relative;  // depth cards only
  double output_scale = 1.0;                        // metres per unit (nominal for relative)
  std::optional<double> train_focal_px;             // f_tr at the network input resolution; metric cards only
  std::vector<cv::Point> ignore_pixels;             // output pixels (x, y) that are always invalid
  std::vector<std::string> class_names;             // segmentation cards
  std::vector<cv::Vec3b> palette_bgr;               // one colour per class (the card writes RGB)
  std::string licence;
  std::string scale_calibration;  // how output_scale was obtained
  std::string notes;

  bool isMetric() const { return task == Task::Depth && output_kind != DepthOutput::Relative && train_focal_px; }
};

// Loads and validates a card. Throws cnnslam::Error naming the card file and the field on any problem
// (missing field, wrong type, bad value, weights file not found).
// Weights are looked for: as given (absolute), relative to the card's folder, then in
// ../shared/models/<shared_folder>/ (shared_folder defaults to the name) relative to the project root (the card
// folder's parent), the current folder, and $CNNSLAM_SHARED_DIR/models/<shared_folder>/.
ModelCard loadModelCard(const std::filesystem::path& card_file);
// Where a card named on the command line is: as given when it exists (or is absolute), else relative to the
// folders above the running executable or their share/cnnslam/ (so build/app/cnnslam finds the project's
// models/, an installed bin/cnnslam share/cnnslam/models/); else as given,
// for loadModelCard to name in its error.
std::filesystem::path resolveModelCardPath(const std::string& card);
// The cards named (resolved as above), or, when none is named, every card (*.yaml) in the project's models/
// folder, sorted. Throws cnnslam::Error when there is no such folder.
std::vector<std::filesystem::path> modelCards(const std::vector<std::string>& named);
// The same from YAML text; `card_path` is used for messages and to resolve relative weights.
ModelCard parseModelCard(const std::string& yaml_text, const std::filesystem::path& card_path);

// The user's cache of fetched weights: $CNNSLAM_CACHE, else $XDG_CACHE_HOME/cnnslam/models, else
// ~/.cache/cnnslam/models; weights sit in <cache>/<shared_folder>/<file>, as in ../shared/models.
std::filesystem::path modelCacheDir();
// Where a card's weights file is looked for, in order: as given when absolute; $CNNSLAM_MODELS (what
// --model-dir sets) /<folder>/<file> and /<file>; next to the card; ../shared/models/<folder>/ beside the
// project and beside the current folder; $CNNSLAM_SHARED_DIR/models/<folder>/; the cache.
std::vector<std::filesystem::path> weightSearchPaths(const std::filesystem::path& card_file,
                                                     const std::string& weights, const std::string& folder);

// What a card says about its weights, and where they are, without loading the network (cnnslam models).
struct WeightsInfo {
  std::filesystem::path card_path;
  std::string name, task, weights, folder, sha256, origin, url, licence;
  std::uintmax_t size = 0;
  std::vector<std::filesystem::path> searched;
  std::optional<std::filesystem::path> found;  // the first of `searched` that is a file
};
// Throws cnnslam::Error naming the card if it cannot be read or lacks name / weights.
WeightsInfo describeWeights(const std::filesystem::path& card_file);
// "" when `file` has the card's size and SHA-256 (those it gives: "" and 0 are not checked), else what differs.
std::string checkWeights(const std::string& sha256, std::uintmax_t size, const std::filesystem::path& file);

const char* toString(Task task);
const char* toString(DepthOutput kind);

}  // namespace cnnslam::cnn
