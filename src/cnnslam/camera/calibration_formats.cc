#include "cnnslam/camera/calibration_formats.h"

#include <spdlog/spdlog.h>

#include <charconv>
#include <cmath>
#include <optional>
#include <sstream>
#include <vector>

#include "cnnslam/util/error.h"

namespace cnnslam::camera::formats {
namespace fs = std::filesystem;

namespace {
constexpr int kMaxImageSide = 100000;
const std::vector<std::string> kDistortionNames = {"k1", "k2", "p1", "p2", "k3"};

// The file and its format, for the errors.
class Source {
 public:
  Source(fs::path path, std::string kind) : path_(std::move(path)), kind_(std::move(kind)) {}
  [[noreturn]] void fail(const std::string& problem) const { throw Error(path_, problem + " (" + kind_ + ")"); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
  std::string kind_;
};

// A number as written, locale-independent. YAML's .nan / .inf spellings count as numbers so that they are
// reported as not finite; a value beyond double's range is infinite.
std::optional<double> parseNumber(std::string s) {
  if (s == ".nan" || s == ".NaN" || s == ".NAN") return std::nan("");
  const bool negative = !s.empty() && s[0] == '-';
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) s.erase(0, 1);
  if (s == ".inf" || s == ".Inf" || s == ".INF") return negative ? -HUGE_VAL : HUGE_VAL;
  if (s.empty() || s[0] == '+' || s[0] == '-') return std::nullopt;
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (end != s.data() + s.size() || ec == std::errc::invalid_argument) return std::nullopt;
  if (ec == std::errc::result_out_of_range) v = HUGE_VAL;
  return negative ? -v : v;
}

double finiteNumber(const Source& src, const std::string& label, const std::string& written) {
  const std::optional<double> v = parseNumber(written);
  if (!v) src.fail(label + " is not a number: '" + written + "'");
  if (!std::isfinite(*v)) src.fail(label + " is not a finite number: '" + written + "'");
  return *v;
}

// A width or height: checked as a double first, so that 3e9 is an error rather than an overflowing cast.
int imageSide(const Source& src, const std::string& label, const std::string& written) {
  const double v = finiteNumber(src, label, written);
  if (v < 1 || v > kMaxImageSide || v != std::floor(v))
    src.fail(label + " must be a whole number of pixels from 1 to " + std::to_string(kMaxImageSide) + ", not '" +
             written + "'");
  return static_cast<int>(v);
}

double focalLength(const Source& src, const std::string& label, const std::string& written) {
  const double v = finiteNumber(src, label, written);
  if (!(v > 0)) src.fail(label + " must be positive, not '" + written + "'");
  return v;
}

ImageSize askImageSize(const ImageSizeSource& image_size, const fs::path& path, const std::string& why) {
  std::optional<ImageSize> size;
  if (image_size) size = image_size();
  if (!size) throw Error(path, "this calibration has no image size: " + why);
  return *size;
}

Distortion distortionOf(const std::vector<double>& v) {
  Distortion d;
  if (v.size() >= 4) d = {v[0], v[1], v[2], v[3], v.size() >= 5 ? v[4] : 0.0};
  return d;
}

PinholeCamera makeCamera(const Source& src, int width, int height, double fx, double fy, double cx, double cy,
                         const Distortion& d) {
  try {
    return PinholeCamera(width, height, fx, fy, cx, cy, d);
  } catch (const Error& e) {
    src.fail(e.what());
  }
}

// The keys of one YAML map; nested maps name their keys "outer.inner".
class Keys {
 public:
  Keys(const YAML::Node& map, const Source& src, std::string prefix = "")
      : map_(map), src_(src), prefix_(std::move(prefix)) {}

  bool has(const std::string& key) const {
    const YAML::Node n = map_[key];
    return n && !n.IsNull();
  }
  std::string label(const std::string& key) const { return "key '" + prefix_ + key + "'"; }
  YAML::Node node(const std::string& key) const {
    if (!has(key)) src_.fail("missing key '" + prefix_ + key + "'");
    return map_[key];
  }
  std::string scalar(const std::string& key) const {
    const YAML::Node n = node(key);
    if (!n.IsScalar()) src_.fail(label(key) + " is not a single value");
    return n.Scalar();
  }
  double number(const std::string& key) const { return finiteNumber(src_, label(key), scalar(key)); }
  double number(const std::string& key, double fallback) const { return has(key) ? number(key) : fallback; }
  double focal(const std::string& key) const { return focalLength(src_, label(key), scalar(key)); }
  int side(const std::string& key) const { return imageSide(src_, label(key), scalar(key)); }
  // A list of numbers; `names` name its items in the errors.
  std::vector<double> numbers(const std::string& key, const std::vector<std::string>& names = {}) const {
    const YAML::Node n = node(key);
    if (!n.IsSequence()) src_.fail(label(key) + " must be a list of numbers");
    std::vector<double> out;
    for (size_t i = 0; i < n.size(); ++i) {
      std::string item = label(key) + " item " + std::to_string(i + 1);
      if (i < names.size()) item += " (" + names[i] + ")";
      if (!n[i].IsScalar()) src_.fail(item + " is not a number");
      out.push_back(finiteNumber(src_, item, n[i].Scalar()));
    }
    return out;
  }
  Keys sub(const std::string& key) const {
    const YAML::Node n = node(key);
    if (!n.IsMap()) src_.fail(label(key) + " must be a map (rows, cols, data)");
    return Keys(n, src_, prefix_ + key + ".");
  }

 private:
  YAML::Node map_;
  const Source& src_;
  std::string prefix_;
};

bool isDsoModelName(const std::string& word) {
  return word == "Pinhole" || word == "RadTan" || word == "FOV" || word == "KannalaBrandt" || word == "EquiDistant";
}

struct TextLine {
  int number = 0;  // in the file, from 1
  std::vector<std::string> tokens;
  std::string at() const { return "line " + std::to_string(number) + ": "; }
  std::string joined() const {
    std::string s;
    for (const auto& t : tokens) s += (s.empty() ? "" : " ") + t;
    return s;
  }
};

// The lines that are neither blank nor '#' comments, split at white space (a '\r' included).
std::vector<TextLine> dataLines(const std::string& text) {
  std::vector<TextLine> lines;
  std::istringstream in(text);
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    std::istringstream fields(line);
    TextLine l{number, {}};
    for (std::string t; fields >> t;) l.tokens.push_back(t);
    if (!l.tokens.empty() && l.tokens[0][0] != '#') lines.push_back(std::move(l));
  }
  return lines;
}
}  // namespace

YamlFormat detectYaml(const YAML::Node& root) {
  if (!root.IsMap()) return YamlFormat::kUnknown;
  bool orb3 = false, orb2 = false, ros = false, own = false;
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) continue;
    const std::string& key = kv.first.Scalar();
    if (key == "File.version" || key.starts_with("Camera1.")) orb3 = true;
    else if (key.starts_with("Camera.")) orb2 = true;
    else if (key == "camera_matrix" || key == "image_width" || key == "image_height" || key == "distortion_model" ||
             key == "distortion_coefficients")
      ros = true;
    else if (key == "width" || key == "height" || key == "fx" || key == "fy" || key == "cx" || key == "cy" ||
             key == "model" || key == "distortion")
      own = true;
  }
  if (orb3) return YamlFormat::kOrbSlam3;
  if (orb2) return YamlFormat::kOrbSlam2;
  if (ros) return YamlFormat::kRosCameraInfo;
  if (own) return YamlFormat::kCnnslam;
  return YamlFormat::kUnknown;
}

bool isTextCalibration(const std::string& text) {
  const std::vector<TextLine> lines = dataLines(text);
  if (lines.empty()) return false;
  const std::string& first = lines[0].tokens[0];
  if (lines[0].joined().find(':') != std::string::npos) return false;  // YAML's "key: value"
  return parseNumber(first).has_value() || isDsoModelName(first);
}

std::string unknownFormatMessage() {
  return "not a camera calibration of a type cnnslam reads: its own YAML (width, height, fx, fy, cx, cy), "
         "ORB-SLAM3 settings (File.version \"1.0\", Camera1.fx ...), ORB-SLAM2 settings (Camera.fx ...), ROS "
         "camera_info YAML (image_width, camera_matrix ...), DSO camera.txt or a DROID-SLAM calibration line "
         "(fx fy cx cy ...); see docs/calibration.md";
}

PinholeCamera readCnnslamYaml(const YAML::Node& root, const fs::path& path) {
  const Source src(path, "a cnnslam camera file");
  const Keys k(root, src);
  if (k.has("model") && k.scalar("model") != "pinhole")
    src.fail("unsupported camera model '" + k.scalar("model") + "' (only 'pinhole')");
  const int width = k.side("width"), height = k.side("height");
  const double fx = k.focal("fx"), fy = k.focal("fy"), cx = k.number("cx"), cy = k.number("cy");
  Distortion d;
  if (k.has("distortion")) {
    const std::vector<double> v = k.numbers("distortion", kDistortionNames);
    if (v.size() != 4 && v.size() != 5)
      src.fail("key 'distortion' must be a list [k1, k2, p1, p2] or [k1, k2, p1, p2, k3], not " +
               std::to_string(v.size()) + " numbers");
    d = distortionOf(v);
  }
  return makeCamera(src, width, height, fx, fy, cx, cy, d);
}

PinholeCamera readOrbSlamSettings(const YAML::Node& root, const fs::path& path, bool version_1,
                                  const ImageSizeSource& image_size) {
  const Source src(path, version_1 ? "an ORB-SLAM3 settings file" : "an ORB-SLAM2 settings file");
  const Keys k(root, src);
  if (version_1) {
    const std::string version = k.scalar("File.version");
    if (version != "1.0") src.fail("File.version '" + version + "' is not one cnnslam reads (only \"1.0\")");
  }
  // ORB-SLAM3 requires the type; ORB-SLAM2's files have none (always a pinhole).
  if (version_1 || k.has("Camera.type")) {
    const std::string type = k.scalar("Camera.type");
    if (type != "PinHole" && type != "Rectified")
      src.fail("Camera.type '" + type + "' is not supported: cnnslam reads PinHole (and Rectified) cameras with "
               "radial-tangential distortion, not fisheye (KannalaBrandt8)");
  }
  const std::string c = version_1 ? "Camera1." : "Camera.";
  const double fx = k.focal(c + "fx"), fy = k.focal(c + "fy"), cx = k.number(c + "cx"), cy = k.number(c + "cy");
  const Distortion d{k.number(c + "k1", 0), k.number(c + "k2", 0), k.number(c + "p1", 0), k.number(c + "p2", 0),
                     k.number(c + "k3", 0)};
  int width = 0, height = 0;
  if (version_1 || k.has("Camera.width") || k.has("Camera.height")) {
    width = k.side("Camera.width");
    height = k.side("Camera.height");
  } else {
    const ImageSize s = askImageSize(image_size, path,
                                     "an ORB-SLAM2 settings file without Camera.width and Camera.height; add them, "
                                     "or use the file where the images give the size (a dataset or a video)");
    width = s.width;
    height = s.height;
  }
  if (version_1 && (k.has("Camera.newWidth") || k.has("Camera.newHeight"))) {
    const int new_width = k.has("Camera.newWidth") ? k.side("Camera.newWidth") : width;
    const int new_height = k.has("Camera.newHeight") ? k.side("Camera.newHeight") : height;
    if (new_width != width || new_height != height)
      spdlog::warn("{}: Camera.newWidth/newHeight ask ORB-SLAM3 to resize the images to {}x{}; cnnslam ignores "
                   "them and uses the {}x{} calibration",
                   path.string(), new_width, new_height, width, height);
  }
  return makeCamera(src, width, height, fx, fy, cx, cy, d);
}

PinholeCamera readRosCameraInfo(const YAML::Node& root, const fs::path& path) {
  const Source src(path, "a ROS camera_info file");
  const Keys k(root, src);
  int width = 0, height = 0;
  std::vector<double> K, D;
  std::string k_label;
  if (k.has("camera_matrix") || k.has("image_width") || k.has("image_height")) {
    // What camera_calibration writes (OpenCV's calibration sample writes the same keys).
    width = k.side("image_width");
    height = k.side("image_height");
    const Keys matrix = k.sub("camera_matrix");
    K = matrix.numbers("data");
    k_label = matrix.label("data");
    if (k.has("distortion_coefficients")) D = k.sub("distortion_coefficients").numbers("data", kDistortionNames);
  } else {
    // The message itself, as `rostopic echo` (K, D) or `ros2 topic echo` (k, d) print it.
    width = k.side("width");
    height = k.side("height");
    const std::string k_key = k.has("k") ? "k" : "K", d_key = k.has("d") ? "d" : "D";
    K = k.numbers(k_key);
    k_label = k.label(k_key);
    if (k.has(d_key)) D = k.numbers(d_key, kDistortionNames);
  }
  if (K.size() != 9)
    src.fail(k_label + " must hold the 9 numbers of the 3x3 camera matrix, not " + std::to_string(K.size()));
  if (K[1] != 0)
    src.fail(k_label + " has a skew of " + std::to_string(K[1]) + "; cnnslam's pinhole camera has none");
  if (K[3] != 0 || K[6] != 0 || K[7] != 0 || K[8] != 1)
    src.fail(k_label + " is not a camera matrix [fx 0 cx, 0 fy cy, 0 0 1]");
  if (!(K[0] > 0) || !(K[4] > 0))
    src.fail(k_label + " has fx = " + std::to_string(K[0]) + ", fy = " + std::to_string(K[4]) +
             "; focal lengths must be positive");

  const std::string model = k.has("distortion_model") ? k.scalar("distortion_model") : "plumb_bob";
  if (model == "plumb_bob") {
    if (D.size() != 0 && D.size() != 4 && D.size() != 5)
      src.fail("distortion_model 'plumb_bob' takes 5 coefficients [k1, k2, p1, p2, k3], not " +
               std::to_string(D.size()));
  } else if (model == "rational_polynomial") {
    // k1 k2 p1 p2 k3 k4 k5 k6 (and OpenCV's thin-prism terms): the same camera as plumb_bob where k4... are 0.
    if (D.size() < 5) src.fail("distortion_model 'rational_polynomial' needs at least 5 coefficients");
    for (size_t i = 5; i < D.size(); ++i)
      if (D[i] != 0)
        src.fail("distortion_model 'rational_polynomial' with a non-zero coefficient " + std::to_string(i + 1) +
                 " (k4, k5, k6 ...) is not supported: cnnslam's camera has k1 k2 p1 p2 k3 only; recalibrate with "
                 "plumb_bob");
  } else {
    src.fail("distortion_model '" + model + "' is not supported: cnnslam reads plumb_bob, and rational_polynomial "
             "with k4 = k5 = k6 = 0");
  }
  return makeCamera(src, width, height, K[0], K[4], K[2], K[5], distortionOf(D));
}

PinholeCamera readTextCalibration(const std::string& text, const fs::path& path, const ImageSizeSource& image_size) {
  const std::vector<TextLine> lines = dataLines(text);
  if (lines.empty()) throw Error(path, "empty calibration file");
  // DSO's camera.txt has the image size on its second line; DROID-SLAM's calib/*.txt is one line.
  const bool dso = lines.size() >= 2;
  const Source src(path, dso ? "a DSO camera.txt" : "a DROID-SLAM calibration");
  const TextLine& l1 = lines[0];
  std::string model;
  size_t first = 0;
  if (!parseNumber(l1.tokens[0])) {
    model = l1.tokens[0];
    first = 1;
  }
  if (!model.empty() && model != "Pinhole" && model != "RadTan")
    src.fail(l1.at() + "DSO's '" + model + "' camera model is not supported: cnnslam reads Pinhole and RadTan "
             "(OpenCV's radial-tangential)");
  const size_t count = l1.tokens.size() - first;
  const bool count_ok = model.empty()        ? (count == 4 || count == 5 || count == 8 || count == 9)
                        : model == "Pinhole" ? (count == 4 || count == 5)
                                             : count == 8;
  if (!count_ok)
    src.fail(l1.at() + "expected fx fy cx cy [k1 k2 p1 p2 [k3]] (DROID-SLAM), or DSO's [Pinhole] fx fy cx cy 0 or "
             "[RadTan] fx fy cx cy k1 k2 p1 p2, not " + std::to_string(count) + " numbers" +
             (model.empty() ? "" : " after '" + model + "'"));
  static const char* const kNames[] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
  std::vector<double> v;
  for (size_t i = 0; i < count; ++i) {
    const std::string name = count == 5 && i == 4 ? "the 5th value" : kNames[i];
    v.push_back(i < 2 ? focalLength(src, l1.at() + name, l1.tokens[first + i])
                      : finiteNumber(src, l1.at() + name, l1.tokens[first + i]));
  }
  // Five numbers without a model name: DSO reads a non-zero fifth as its FOV (ATAN) model; with "Pinhole" it
  // ignores the fifth.
  if (count == 5 && model.empty() && v[4] != 0)
    src.fail(l1.at() + "a 5th value of '" + l1.tokens[first + 4] + "' means DSO's FOV (ATAN) model, which cnnslam "
             "does not read (a pinhole has 0 there)");
  double fx = v[0], fy = v[1], cx = v[2], cy = v[3];
  Distortion d;
  if (count >= 8) d = {v[4], v[5], v[6], v[7], count == 9 ? v[8] : 0.0};
  // DSO's rule (Undistort::readFromFile): cx and cy both below 1 mean values relative to the image size.
  const bool relative = cx < 1 && cy < 1;

  int width = 0, height = 0;
  if (dso) {
    const TextLine& l2 = lines[1];
    if (l2.tokens.size() != 2) src.fail(l2.at() + "expected the image size 'width height', not '" + l2.joined() + "'");
    width = imageSide(src, l2.at() + "width", l2.tokens[0]);
    height = imageSide(src, l2.at() + "height", l2.tokens[1]);
    if (relative) {
      // Relative values take pixel (0,0) as the area [0,1]^2; cnnslam (as DSO) puts its centre at 0: hence -0.5.
      fx *= width;
      fy *= height;
      cx = cx * width - 0.5;
      cy = cy * height - 0.5;
    }
    // Lines 3-4 are DSO's output camera: "crop" / "full" / "none" or fx fy cx cy 0, and its size. cnnslam
    // undistorts with its own choice of camera, so a different output is ignored, and said so.
    if (lines.size() >= 3) {
      const std::string out = lines[2].joined();
      std::optional<ImageSize> out_size;
      if (lines.size() >= 4 && lines[3].tokens.size() == 2) {
        const auto w = parseNumber(lines[3].tokens[0]), h = parseNumber(lines[3].tokens[1]);
        if (w && h && *w >= 1 && *h >= 1 && *w <= kMaxImageSide && *h <= kMaxImageSide)
          out_size = ImageSize{static_cast<int>(*w), static_cast<int>(*h)};
      }
      const bool out_camera = out != "crop" && out != "full" && out != "none";
      if (out_camera || (out_size && (out_size->width != width || out_size->height != height)))
        spdlog::warn("{}: ignoring lines 3-4 (DSO's output camera '{}'{}): cnnslam uses the {}x{} input "
                     "calibration and undistorts the images itself",
                     path.string(), out,
                     out_size ? " at " + std::to_string(out_size->width) + "x" + std::to_string(out_size->height) : "",
                     width, height);
    }
  } else {
    if (relative)
      src.fail(l1.at() + "cx and cy below 1 look like DSO's relative values, which need the image size: add a "
               "second line 'width height'");
    const ImageSize s = askImageSize(image_size, path,
                                     "a DROID-SLAM calibration line gives only fx fy cx cy [k1 k2 p1 p2 [k3]]; use "
                                     "it where the images give the size (a dataset or a video), or add a second "
                                     "line 'width height' (DSO's camera.txt layout)");
    width = s.width;
    height = s.height;
  }
  return makeCamera(src, width, height, fx, fy, cx, cy, d);
}

}  // namespace cnnslam::camera::formats
