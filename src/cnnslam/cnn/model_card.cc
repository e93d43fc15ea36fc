#include "cnnslam/cnn/model_card.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/sha256.h"
#include "cnnslam/util/error.h"

namespace cnnslam::cnn {
namespace fs = std::filesystem;

namespace {

struct Reader {
  const fs::path& card;

  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw Error(card, "field '" + field + "': " + problem);
  }
  YAML::Node require(const YAML::Node& parent, const std::string& key, const std::string& field) const {
    if (!parent.IsMap() || !parent[key]) fail(field, "missing");
    return parent[key];
  }
  std::string text(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(field, "expected a string");
    return n.as<std::string>();
  }
  // A number, or a fraction written "a/b" (e.g. scale: 1/255).
  double number(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(field, "expected a number");
    const std::string s = n.as<std::string>();
    double v = 0;
    const auto slash = s.find('/');
    try {
      size_t used = 0;
      if (slash == std::string::npos) {
        v = std::stod(s, &used);
        if (used != s.size()) throw std::invalid_argument(s);
      } else {
        const std::string a = s.substr(0, slash), b = s.substr(slash + 1);
        size_t ua = 0, ub = 0;
        const double num = std::stod(a, &ua), den = std::stod(b, &ub);
        if (ua != a.size() || ub != b.size() || den == 0) throw std::invalid_argument(s);
        v = num / den;
      }
    } catch (const std::exception&) {
      fail(field, "expected a number, got '" + s + "'");
    }
    if (!std::isfinite(v)) fail(field, "not a finite number");
    return v;
  }
  int positiveInt(const YAML::Node& n, const std::string& field) const {
    const double v = number(n, field);
    if (v != std::floor(v) || v <= 0 || v > 100000) fail(field, "expected a positive integer");
    return static_cast<int>(v);
  }
  // A pixel coordinate: checked as a number before it becomes an int (a cast of 1e20 is undefined).
  int pixelIndex(const YAML::Node& n, const std::string& field) const {
    const double v = number(n, field);
    if (v != std::floor(v) || v < 0 || v > 100000) fail(field, "expected a pixel coordinate (an integer >= 0)");
    return static_cast<int>(v);
  }
  std::array<double, 3> triple(const YAML::Node& n, const std::string& field) const {
    if (!n.IsSequence() || n.size() != 3) fail(field, "expected a list of 3 numbers");
    return {number(n[0], field), number(n[1], field), number(n[2], field)};
  }
  bool isNone(const YAML::Node& n) const {
    return n.IsNull() || (n.IsScalar() && (n.as<std::string>() == "none" || n.as<std::string>() == "null"));
  }
};

std::optional<fs::path> firstFile(const std::vector<fs::path>& candidates) {
  for (const auto& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return fs::weakly_canonical(c, ec);
  }
  return std::nullopt;
}

std::string searchedList(const std::vector<fs::path>& searched) {
  std::string s;
  for (const auto& p : searched) s += (s.empty() ? "" : ", ") + p.string();
  return s;
}

std::string optionalText(const YAML::Node& root, const char* key) {
  const YAML::Node n = root[key];
  return n && n.IsScalar() ? n.as<std::string>() : std::string();
}
}  // namespace

const char* toString(Task task) { return task == Task::Depth ? "depth" : "segmentation"; }
const char* toString(DepthOutput kind) {
  switch (kind) {
    case DepthOutput::Metric: return "metric";
    case DepthOutput::Inverse: return "inverse";
    case DepthOutput::Relative: return "relative";
  }
  return "?";
}

namespace {
YAML::Node loadCardYaml(const std::string& yaml_text, const fs::path& card_path) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw Error(card_path, std::string("not valid YAML: ") + e.msg);
  }
  if (!root.IsMap()) throw Error(card_path, "expected a YAML map (a model card)");
  return root;
}
}  // namespace

ModelCard parseModelCard(const std::string& yaml_text, const fs::path& card_path) {
  const YAML::Node root = loadCardYaml(yaml_text, card_path);
  const Reader r{card_path};
  ModelCard c;
  c.card_path = card_path;
  try {
    c.name = r.text(r.require(root, "name", "name"), "name");
    const std::string task = r.text(r.require(root, "task", "task"), "task");
    if (task == "depth") c.task = Task::Depth;
    else if (task == "segmentation") c.task = Task::Segmentation;
    else r.fail("task", "expected 'depth' or 'segmentation', got '" + task + "'");

    const std::string weights = r.text(r.require(root, "weights", "weights"), "weights");
    const std::string folder = root["shared_folder"] ? r.text(root["shared_folder"], "shared_folder") : c.name;
    if (root["sha256"]) c.weights_sha256 = r.text(root["sha256"], "sha256");
    if (root["size_bytes"]) {
      const double size = r.number(root["size_bytes"], "size_bytes");
      if (size != std::floor(size) || size < 1 || size > 1e12) r.fail("size_bytes", "expected a whole number of bytes");
      c.weights_size = static_cast<std::uintmax_t>(size);
    }
    c.origin = optionalText(root, "origin");
    const std::vector<fs::path> searched = weightSearchPaths(card_path, weights, folder);
    const auto found = firstFile(searched);
    if (!found)
      r.fail("weights", "file '" + weights + "' not found; looked in " + searchedList(searched) +
                            ". Get it with: cnnslam models fetch --from DIR_OR_URL (docs/models.md)");
    c.weights = *found;
    if (const std::string problem = checkWeights(c.weights_sha256, c.weights_size, c.weights); !problem.empty())
      r.fail("weights", c.weights.string() + ": " + problem);

    const YAML::Node in = r.require(root, "input", "input");
    c.input_width = r.positiveInt(r.require(in, "width", "input.width"), "input.width");
    c.input_height = r.positiveInt(r.require(in, "height", "input.height"), "input.height");
    const std::string order = r.text(r.require(in, "channel_order", "input.channel_order"), "input.channel_order");
    if (order == "rgb") c.channel_order = ChannelOrder::Rgb;
    else if (order == "bgr") c.channel_order = ChannelOrder::Bgr;
    else r.fail("input.channel_order", "expected 'rgb' or 'bgr', got '" + order + "'");
    c.scale = r.number(r.require(in, "scale", "input.scale"), "input.scale");
    if (c.scale <= 0) r.fail("input.scale", "must be positive");
    c.mean = r.triple(r.require(in, "mean", "input.mean"), "input.mean");
    c.std = r.triple(r.require(in, "std", "input.std"), "input.std");
    for (double s : c.std)
      if (s <= 0) r.fail("input.std", "must be positive");

    const YAML::Node out = r.require(root, "output", "output");
    c.output_width = out["width"] ? r.positiveInt(out["width"], "output.width") : c.input_width;
    c.output_height = out["height"] ? r.positiveInt(out["height"], "output.height") : c.input_height;
    c.output_channels = r.positiveInt(r.require(out, "channels", "output.channels"), "output.channels");
    if (const YAML::Node ig = out["ignore_pixels"]) {
      if (!ig.IsSequence()) r.fail("output.ignore_pixels", "expected a list of [x, y] pairs");
      for (const auto& p : ig) {
        if (!p.IsSequence() || p.size() != 2) r.fail("output.ignore_pixels", "expected a list of [x, y] pairs");
        const int x = r.pixelIndex(p[0], "output.ignore_pixels");
        const int y = r.pixelIndex(p[1], "output.ignore_pixels");
        if (x < 0 || y < 0 || x >= c.output_width || y >= c.output_height)
          r.fail("output.ignore_pixels", "pixel outside the output");
        c.ignore_pixels.emplace_back(x, y);
      }
    }

    if (c.task == Task::Depth) {
      if (c.output_channels != 1) r.fail("output.channels", "a depth network has 1 output channel");
      const std::string kind = r.text(r.require(out, "kind", "output.kind"), "output.kind");
      if (kind == "metric") c.output_kind = DepthOutput::Metric;
      else if (kind == "inverse") c.output_kind = DepthOutput::Inverse;
      else if (kind == "relative") c.output_kind = DepthOutput::Relative;
      else r.fail("output.kind", "expected 'metric', 'inverse' or 'relative', got '" + kind + "'");
      c.output_scale = r.number(r.require(out, "scale", "output.scale"), "output.scale");
      if (c.output_scale <= 0) r.fail("output.scale", "must be positive");
      const YAML::Node f = r.require(out, "train_focal_px", "output.train_focal_px");
      if (!r.isNone(f)) {
        c.train_focal_px = r.number(f, "output.train_focal_px");
        if (*c.train_focal_px <= 0) r.fail("output.train_focal_px", "must be positive");
      }
      if (c.output_kind == DepthOutput::Metric && !c.train_focal_px)
        r.fail("output.train_focal_px", "a metric network needs its training focal length (eq. 5)");
      if (c.output_kind == DepthOutput::Relative && c.train_focal_px)
        r.fail("output.train_focal_px", "a relative network has none (write 'none')");
      c.scale_calibration = r.text(r.require(root, "scale_calibration", "scale_calibration"), "scale_calibration");
    } else {
      const YAML::Node names = r.require(root, "classes", "classes");
      if (!names.IsSequence() || names.size() == 0) r.fail("classes", "expected a list of class names");
      for (const auto& n : names) c.class_names.push_back(r.text(n, "classes"));
      if (static_cast<int>(c.class_names.size()) != c.output_channels)
        r.fail("classes", "has " + std::to_string(c.class_names.size()) + " names but output.channels is " +
                              std::to_string(c.output_channels));
      const YAML::Node pal = r.require(root, "palette", "palette");
      if (!pal.IsSequence() || pal.size() != c.class_names.size())
        r.fail("palette", "expected one [r, g, b] colour per class");
      for (const auto& p : pal) {
        const auto rgb = r.triple(p, "palette");
        for (double v : rgb)
          if (v < 0 || v > 255) r.fail("palette", "colour components must be 0..255");
        c.palette_bgr.emplace_back(static_cast<uchar>(rgb[2]), static_cast<uchar>(rgb[1]), static_cast<uchar>(rgb[0]));
      }
    }
    c.licence = r.text(r.require(root, "licence", "licence"), "licence");
    if (root["notes"]) c.notes = r.text(root["notes"], "notes");
  } catch (const YAML::Exception& e) {
    throw Error(card_path, std::string("bad YAML value: ") + e.msg);
  }
  return c;
}

ModelCard loadModelCard(const fs::path& card_file) {
  return parseModelCard(util::readTextFile(card_file, "model card"), card_file);
}

fs::path modelCacheDir() {
  if (const char* env = std::getenv("CNNSLAM_CACHE"); env && *env) return fs::path(env);
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg) return fs::path(xdg) / "cnnslam" / "models";
  if (const char* home = std::getenv("HOME"); home && *home) return fs::path(home) / ".cache" / "cnnslam" / "models";
  return fs::path(".cache") / "cnnslam" / "models";
}

std::vector<fs::path> weightSearchPaths(const fs::path& card, const std::string& weights, const std::string& folder) {
  std::vector<fs::path> candidates;
  const fs::path w(weights);
  if (w.is_absolute()) return {w};
  const fs::path name = w.filename();
  if (const char* dir = std::getenv("CNNSLAM_MODELS"); dir && *dir) {
    candidates.push_back(fs::path(dir) / folder / name);
    candidates.push_back(fs::path(dir) / name);
  }
  const fs::path card_dir = card.parent_path().empty() ? fs::path(".") : card.parent_path();
  candidates.push_back(card_dir / w);
  candidates.push_back(card_dir / ".." / ".." / "shared" / "models" / folder / name);
  candidates.push_back(fs::path("..") / "shared" / "models" / folder / name);
  if (const char* env = std::getenv("CNNSLAM_SHARED_DIR"); env && *env)
    candidates.push_back(fs::path(env) / "models" / folder / name);
  candidates.push_back(modelCacheDir() / folder / name);
  return candidates;
}

WeightsInfo describeWeights(const fs::path& card_file) {
  const YAML::Node root = loadCardYaml(util::readTextFile(card_file, "model card"), card_file);
  WeightsInfo info;
  info.card_path = card_file;
  info.name = optionalText(root, "name");
  info.weights = optionalText(root, "weights");
  if (info.name.empty() || info.weights.empty()) throw Error(card_file, "a model card needs 'name' and 'weights'");
  info.task = optionalText(root, "task");
  info.folder = root["shared_folder"] ? optionalText(root, "shared_folder") : info.name;
  info.sha256 = optionalText(root, "sha256");
  info.origin = optionalText(root, "origin");
  info.url = optionalText(root, "url");
  info.licence = optionalText(root, "licence");
  try {
    if (root["size_bytes"]) info.size = root["size_bytes"].as<std::uintmax_t>();
  } catch (const YAML::Exception&) {
    throw Error(card_file, "field 'size_bytes': expected a whole number of bytes");
  }
  info.searched = weightSearchPaths(card_file, info.weights, info.folder);
  info.found = firstFile(info.searched);
  return info;
}

std::string checkWeights(const std::string& sha256, std::uintmax_t expected_size, const fs::path& file) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec) return "cannot read its size: " + ec.message();
  if (expected_size && size != expected_size)
    return "is " + std::to_string(size) + " bytes, the card says " + std::to_string(expected_size) +
           " (a partial download, or another file?)";
  if (!sha256.empty()) {
    const std::string sum = util::sha256File(file);
    if (sum != sha256) return "SHA-256 " + sum + " differs from the card's " + sha256 + " (another file?)";
  }
  return "";
}

std::filesystem::path resolveModelCardPath(const std::string& card) {
  namespace fs = std::filesystem;
  const fs::path p(card);
  std::error_code ec;
  if (fs::exists(p, ec) || p.is_absolute()) return p;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    // A build tree (build/app/cnnslam finds the project's models/) or an installed one (bin/cnnslam finds
    // share/cnnslam/models/).
    for (fs::path dir = exe.parent_path(); !dir.empty() && dir != dir.root_path(); dir = dir.parent_path()) {
      if (fs::exists(dir / p, ec)) return dir / p;
      if (fs::exists(dir / "share" / "cnnslam" / p, ec)) return dir / "share" / "cnnslam" / p;
    }
  }
  return p;
}

std::vector<fs::path> modelCards(const std::vector<std::string>& named) {
  std::vector<fs::path> out;
  for (const std::string& n : named) out.push_back(resolveModelCardPath(n));
  if (!named.empty()) return out;
  const fs::path dir = resolveModelCardPath("models");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(dir, "no models/ folder of cards found (name the cards)");
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".yaml") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace cnnslam::cnn
