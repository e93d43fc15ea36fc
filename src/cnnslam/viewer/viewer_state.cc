#include "cnnslam/viewer/viewer_state.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/map/model_ply.h"
#include "cnnslam/util/error.h"

namespace cnnslam::viewer {
namespace fs = std::filesystem;

namespace {
// An image's BGR colour as the page takes it: RGB in [0, 1].
Eigen::Vector3f rgb(const cv::Vec3b& bgr) { return {bgr[2] / 255.0f, bgr[1] / 255.0f, bgr[0] / 255.0f}; }
}  // namespace

ViewerState::ViewerState(camera::PinholeCamera camera, ViewerSettings settings)
    : camera_(std::move(camera)), settings_(settings) {
  if (settings_.point_stride_px < 1) settings_.point_stride_px = 1;
}

Eigen::Vector3d ViewerState::framePosition(const FrameRecord& f) const {
  const auto it = keyframes_.find(f.keyframe_id);
  if (it == keyframes_.end()) return f.position_w;
  const Keyframe& k = it->second;
  // S_w_kf * T_kf_c: the frame's offset in the key-frame's units.
  return k.T_w_kf.block<3, 3>(0, 0) * (k.scale * f.T_kf_c.block<3, 1>(0, 3)) + k.T_w_kf.block<3, 1>(0, 3);
}

void ViewerState::onFrame(const publish::FrameReport& r) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (!any_frame_) first_frame_ = now;
  any_frame_ = true;
  last_frame_ = now;
  FrameRecord f;
  f.tracked = r.tracked;
  f.position_w = r.T_w_c.translation();
  const auto it = odometry_poses_.find(r.keyframe_id);
  if (it != odometry_poses_.end()) {
    f.keyframe_id = r.keyframe_id;
    f.T_kf_c = it->second.inverse().matrix() * r.T_w_c.matrix();
  }
  frames_.push_back(f);
  if (!r.tracked) ++lost_;
  last_index_ = r.index;
  last_tracked_ = r.tracked;
  last_failure_ = r.failure;
  status_ = "running";
  ++version_;
}

void ViewerState::onKeyframe(const publish::KeyframeReport& r) {
  std::lock_guard<std::mutex> lock(mutex_);
  Keyframe& k = keyframes_[r.id];
  if (!r.final) {
    odometry_poses_[r.id] = r.T_w_kf;
    k.T_w_kf = r.T_w_kf.matrix();
    k.scale = 1.0;
  }
  if (r.final && !r.depth_m.empty() && !r.image_bgr.empty() && r.image_bgr.size() == r.depth_m.size()) {
    const camera::PinholeCamera cam = camera_.scaled(r.depth_m.cols, r.depth_m.rows);
    k.points_kf.clear();
    k.colours.clear();
    const int step = settings_.point_stride_px;
    for (int y = step / 2; y < r.depth_m.rows; y += step)
      for (int x = step / 2; x < r.depth_m.cols; x += step) {
        const float z = r.depth_m.at<float>(y, x);
        if (!(z > 0) || !std::isfinite(z)) continue;
        k.points_kf.emplace_back(static_cast<float>((x - cam.cx()) / cam.fx() * z),
                                 static_cast<float>((y - cam.cy()) / cam.fy() * z), z);
        k.colours.push_back(rgb(r.image_bgr.at<cv::Vec3b>(y, x)));
      }
  }
  ++version_;
  ++points_version_;
}

void ViewerState::onKeyframePoses(const publish::KeyframePosesReport& r) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [id, S] : r.S_w_kf) {
    Keyframe& k = keyframes_[id];
    k.T_w_kf = S.toSE3().matrix();
    k.scale = S.scale();
  }
  ++version_;
  ++points_version_;
}

nlohmann::json ViewerState::legend(const std::vector<int>& labels, const std::vector<Eigen::Vector3f>& class_colours,
                                   const std::vector<std::string>& names) {
  std::map<int, std::pair<Eigen::Vector3f, std::size_t>> counted;  // label -> colour, points
  for (std::size_t i = 0; i < labels.size() && i < class_colours.size(); ++i) {
    if (labels[i] < 0) continue;
    auto [it, added] = counted.try_emplace(labels[i], class_colours[i], 0);
    ++it->second.second;
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [label, entry] : counted) {
    const std::string name = label < static_cast<int>(names.size()) ? names[static_cast<std::size_t>(label)]
                                                                    : "class " + std::to_string(label);
    out.push_back({{"id", label},
                   {"name", name},
                   {"colour", {entry.first.x(), entry.first.y(), entry.first.z()}},
                   {"points", entry.second}});
  }
  return out;
}

void ViewerState::onModel(const publish::ModelReport& r) {
  // Converted outside the lock: the server may be reading the last one.
  const std::size_t n = std::min(r.positions_w.size(), r.colours_bgr.size());
  std::vector<Eigen::Vector3f> points(r.positions_w.begin(), r.positions_w.begin() + static_cast<long>(n));
  std::vector<Eigen::Vector3f> colours, class_colours;
  colours.reserve(n);
  for (std::size_t i = 0; i < n; ++i) colours.push_back(rgb(r.colours_bgr[i]));
  nlohmann::json classes = nlohmann::json::array();
  if (r.labels.size() == n && !r.palette_bgr.empty()) {
    class_colours.reserve(n);
    for (int label : r.labels)
      class_colours.push_back(label >= 0 && label < static_cast<int>(r.palette_bgr.size())
                                  ? rgb(r.palette_bgr[static_cast<std::size_t>(label)])
                                  : Eigen::Vector3f(0.5f, 0.5f, 0.5f));
    classes = legend(r.labels, class_colours, r.class_names);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  model_points_ = std::move(points);
  model_colours_ = std::move(colours);
  model_class_colours_ = std::move(class_colours);
  model_keyframes_ = r.keyframe_ids;
  std::sort(model_keyframes_.begin(), model_keyframes_.end());
  classes_ = std::move(classes);
  model_ = {{"points", n}, {"keyframes", r.keyframe_ids.size()}, {"final", r.final}, {"optimisation", r.optimisation}};
  ++version_;
  ++points_version_;
}

void ViewerState::setCurrentImage(const cv::Mat& bgr) {
  if (bgr.empty() || bgr.type() != CV_8UC3) return;
  const auto now = std::chrono::steady_clock::now();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!jpeg_.empty() && std::chrono::duration<double>(now - last_image_).count() < settings_.image_interval_s) return;
    last_image_ = now;
  }
  // Encoded outside the lock: the server may be reading the last one.
  cv::Mat small;
  const double f = std::min(1.0, static_cast<double>(settings_.image_width) / bgr.cols);
  cv::resize(bgr, small, cv::Size(), f, f, cv::INTER_AREA);
  std::vector<uchar> buf;
  cv::imencode(".jpg", small, buf, {cv::IMWRITE_JPEG_QUALITY, 80});
  std::lock_guard<std::mutex> lock(mutex_);
  jpeg_.assign(buf.begin(), buf.end());
}

void ViewerState::setStatus(const std::string& status) {
  std::lock_guard<std::mutex> lock(mutex_);
  status_ = status;
  ++version_;
}

nlohmann::json ViewerState::state() const {
  std::lock_guard<std::mutex> lock(mutex_);
  nlohmann::json j;
  j["status"] = status_;
  j["frames"] = frames_.size();
  j["keyframes"] = keyframes_.size();
  j["lost"] = lost_;
  double fps = fixed_fps_;
  if (fps < 0) {
    const double span = std::chrono::duration<double>(last_frame_ - first_frame_).count();
    fps = frames_.size() > 1 && span > 0 ? (frames_.size() - 1) / span : 0.0;
  }
  j["fps"] = fps;
  j["current"] = {{"index", last_index_}, {"tracked", last_tracked_}, {"failure", last_failure_}};
  nlohmann::json traj = nlohmann::json::array();
  for (const FrameRecord& f : frames_) {
    const Eigen::Vector3d p = framePosition(f);
    traj.push_back({p.x(), p.y(), p.z()});
  }
  j["trajectory"] = std::move(traj);
  nlohmann::json kfs = nlohmann::json::array();
  for (const auto& [id, k] : keyframes_) {
    std::vector<double> m(16);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m[static_cast<std::size_t>(r * 4 + c)] = k.T_w_kf(r, c);
    kfs.push_back({{"id", id}, {"T_w_c", m}, {"scale", k.scale}});
  }
  j["keyframe_poses"] = std::move(kfs);
  j["camera"] = {{"width", camera_.width()}, {"height", camera_.height()}, {"fx", camera_.fx()},
                 {"fy", camera_.fy()},       {"cx", camera_.cx()},         {"cy", camera_.cy()}};
  std::size_t points = model_points_.size();
  for (const auto& [id, k] : keyframes_)
    if (!inModel(id)) points += k.points_kf.size();
  j["points"] = points;
  j["classes"] = classes_;
  j["model"] = model_;
  j["version"] = version_;
  j["points_version"] = points_version_;
  return j;
}

std::string ViewerState::pointsBinary(bool by_class) const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<float> v;
  const auto put = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& c) {
    v.insert(v.end(), {p.x(), p.y(), p.z(), c.x(), c.y(), c.z()});
  };
  const std::vector<Eigen::Vector3f>& model_colours =
      by_class && !model_class_colours_.empty() ? model_class_colours_ : model_colours_;
  for (std::size_t i = 0; i < model_points_.size(); ++i) put(model_points_[i], model_colours[i]);
  for (const auto& [id, k] : keyframes_) {
    if (inModel(id)) continue;
    const Eigen::Matrix3f R = (k.T_w_kf.block<3, 3>(0, 0) * k.scale).cast<float>();
    const Eigen::Vector3f t = k.T_w_kf.block<3, 1>(0, 3).cast<float>();
    for (std::size_t i = 0; i < k.points_kf.size(); ++i) put(R * k.points_kf[i] + t, k.colours[i]);
  }
  std::string out(v.size() * sizeof(float), '\0');
  if (!v.empty()) std::memcpy(out.data(), v.data(), out.size());
  return out;
}

std::string ViewerState::frameJpeg() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return jpeg_;
}

std::unique_ptr<ViewerState> ViewerState::fromRunFolder(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(dir, "is not a run folder");
  if (!fs::is_regular_file(dir / "trajectory.txt", ec))
    throw Error(dir / "trajectory.txt", "missing: not a folder that cnnslam run wrote");
  std::unique_ptr<ViewerState> state(new ViewerState());
  ViewerState& s = *state;
  // The processing camera is not in the folder's files; a nominal one draws the frustums' shape.
  s.camera_ = camera::PinholeCamera(320, 240, 260, 260, 159.5, 119.5);
  const nlohmann::json run = [&] {
    const fs::path p = dir / "run.json";
    if (!fs::is_regular_file(p, ec)) return nlohmann::json();
    try {
      std::ifstream in(p);
      return nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      throw Error(p, std::string("not valid JSON: ") + e.what());
    }
  }();
  if (run.contains("processing")) {
    const int w = run["processing"].value("width", 320), h = run["processing"].value("height", 240);
    s.camera_ = camera::PinholeCamera(w, h, 0.8125 * w, 0.8125 * w, 0.5 * w - 0.5, 0.5 * h - 0.5);
  }
  for (const data::StampedPose& p : io::readTrajectoryTum(dir / "trajectory.txt")) {
    FrameRecord f;
    f.position_w = p.T_w_c.translation();
    f.tracked = true;
    s.frames_.push_back(f);
  }
  if (fs::is_regular_file(dir / "keyframes.txt", ec)) {
    int id = 0;
    for (const data::StampedPose& p : io::readTrajectoryTum(dir / "keyframes.txt")) s.keyframes_[id++].T_w_kf = p.T_w_c.matrix();
  }
  if (fs::is_regular_file(dir / "map.ply", ec))
    for (const map::ModelPoint& m : map::readModelPly(dir / "map.ply")) {
      s.model_points_.push_back(m.position_w);
      s.model_colours_.push_back(rgb(m.colour_bgr));
    }
  // The same model by class (ModelBuilder writes both from one point list): colours and the legend.
  if (fs::is_regular_file(dir / "map_semantic.ply", ec) && !s.model_points_.empty()) {
    const std::vector<map::ModelPoint> semantic = map::readModelPly(dir / "map_semantic.ply");
    if (semantic.size() != s.model_points_.size())
      throw Error(dir / "map_semantic.ply", std::to_string(semantic.size()) + " points, map.ply has " +
                                                std::to_string(s.model_points_.size()) + ": not the same model");
    std::vector<std::string> names;
    if (run.contains("global_model") && run["global_model"].contains("semantic"))
      names = run["global_model"]["semantic"].value("classes", std::vector<std::string>{});
    std::vector<int> labels;
    for (const map::ModelPoint& m : semantic) {
      s.model_class_colours_.push_back(rgb(m.colour_bgr));
      labels.push_back(m.label);
    }
    s.classes_ = legend(labels, s.model_class_colours_, names);
  }
  if (!s.model_points_.empty())
    s.model_ = {{"points", s.model_points_.size()}, {"keyframes", s.keyframes_.size()}, {"final", true}, {"optimisation", 0}};
  if (run.contains("counts")) s.lost_ = run["counts"].value("lost_frames", 0);
  if (run.contains("timing")) s.fixed_fps_ = run["timing"].value("fps", 0.0);
  s.status_ = "finished run " + dir.string() + " (" + run.value("ended", std::string("?")) + ")";
  s.last_index_ = static_cast<int>(s.frames_.size()) - 1;
  s.last_tracked_ = true;
  return state;
}

}  // namespace cnnslam::viewer
