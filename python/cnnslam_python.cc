// The Python API (pybind11): cnnslam.Camera, cnnslam.System over cnnslam::system::System, numpy in and out.
//   import cnnslam
//   slam = cnnslam.System(cnnslam.Camera(640, 480, 525, 525, 319.5, 239.5), config={"sequential": True})
//   T_w_c = slam.track(bgr_uint8_hxwx3, timestamp)   # 4x4 camera-to-world, or None when lost
//   slam.finish(); slam.trajectory()                  # N x 8: t tx ty tz qx qy qz qw (after the pose graph)
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <opencv2/core.hpp>

#include "cnnslam/camera/pinhole_camera.h"
#include "cnnslam/system/keyframe_maps.h"
#include "cnnslam/system/run_files.h"
#include "cnnslam/system/system.h"
#include "cnnslam/system/system_config.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace py = pybind11;
using namespace cnnslam;

namespace {

// A Python dict (str keys; nested dicts, bool, int, float, str values) as JSON, for applyConfigJson.
nlohmann::json toJson(const py::handle& h) {
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) return h.cast<long long>();
  if (py::isinstance<py::float_>(h)) return h.cast<double>();
  if (py::isinstance<py::str>(h)) return h.cast<std::string>();
  if (py::isinstance<py::dict>(h)) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& kv : h.cast<py::dict>()) j[py::str(kv.first).cast<std::string>()] = toJson(kv.second);
    return j;
  }
  throw Error("config: values must be bool, int, float, str or a dict of them, got " +
              py::str(py::type::of(h)).cast<std::string>());
}

py::array_t<double> matrix4(const geometry::SE3& T) {
  py::array_t<double> out({4, 4});
  auto m = out.mutable_unchecked<2>();
  const Eigen::Matrix4d M = T.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = M(r, c);
  return out;
}

py::array_t<float> image(const cv::Mat& m) {
  if (m.empty()) return py::array_t<float>();
  cv::Mat f;
  m.convertTo(f, CV_32F);
  py::array_t<float> out({f.rows, f.cols});
  auto a = out.mutable_unchecked<2>();
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) a(y, x) = f.at<float>(y, x);
  return out;
}

// A relative path that does not exist from the working folder: the first folder above the module that has it.
std::string nearModule(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty() || fs::path(path).is_absolute() || fs::exists(path, ec)) return path;
  const fs::path module = py::module_::import("cnnslam").attr("__file__").cast<std::string>();
  for (fs::path dir = fs::absolute(module).parent_path(); !dir.empty() && dir != dir.root_path(); dir = dir.parent_path())
    if (fs::exists(dir / path, ec)) return (dir / path).string();
  return path;
}

class PySystem {
 public:
  PySystem(const camera::PinholeCamera& camera, const py::object& config, bool sequential, bool with_depth)
      : with_depth_(with_depth) {
    system::SystemConfig c;
    if (!config.is_none()) {
      if (py::isinstance<py::str>(config)) system::loadConfigYaml(config.cast<std::string>(), c);
      else if (py::isinstance<py::dict>(config)) system::applyConfigJson(toJson(config), c, "config");
      else throw Error("config: a YAML file's path or a dict");
    }
    if (sequential) c.sequential = true;
    // Cards named relative to the project (the defaults: models/...) are found from here as from the
    // program: beside the module or in a folder above it (build/python -> the checkout).
    for (std::string* card : {&c.model, &c.semantic_model}) *card = nearModule(*card);
    system::SystemInput input;
    input.has_depth = with_depth;
    input.describe = "the Python frames";
    system_ = std::make_unique<system::System>(camera, c, input);
    system_->addSink(&model_sink_);
  }

  py::object track(const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>& bgr,
                   double timestamp_s, const py::object& depth, double depth_factor) {
    if (bgr.ndim() != 3 || bgr.shape(2) != 3)
      throw Error("track: the image must be an H x W x 3 uint8 (BGR) array");
    data::Frame frame;
    if (!depth.is_none()) {
      if (!with_depth_) throw Error("track: a depth image for a System made without with_depth=True");
      frame.depth_m = depthImage(depth, depth_factor, static_cast<int>(bgr.shape(0)), static_cast<int>(bgr.shape(1)));
    } else if (with_depth_) {
      throw Error("track: this System was made with_depth=True: every frame needs its depth image");
    }
    frame.index = index_++;
    frame.timestamp_s = timestamp_s;
    // Copied: the system keeps key-frame images beyond this call.
    frame.image_bgr = cv::Mat(static_cast<int>(bgr.shape(0)), static_cast<int>(bgr.shape(1)), CV_8UC3,
                              const_cast<std::uint8_t*>(bgr.data()))
                          .clone();
    publish::FrameReport r;
    {
      py::gil_scoped_release release;
      r = system_->track(frame);
    }
    if (!r.tracked) return py::none();
    return matrix4(r.T_w_c);
  }

  void finish() {
    std::string error;
    {
      py::gil_scoped_release release;
      error = system_->finish();
      if (error.empty()) error = system_->buildModel();
    }
    finished_ = true;
    if (!error.empty()) throw Error("finish: " + error);
  }

  // The files `cnnslam run --out` writes (system/run_files.h) and run.json, into `folder`; their names.
  py::list save(const std::string& folder, bool overwrite) {
    if (!finished_) throw Error("save: finish() the run first");
    const std::filesystem::path out(folder);
    system::prepareRunFolder(out, overwrite);
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (!std::filesystem::is_directory(out, ec)) throw Error(out, "cannot create the output folder");
    system::RunFiles files;
    nlohmann::json run;
    {
      py::gil_scoped_release release;
      files = system::writeRunFiles(*system_, out, nullptr);
      const std::string ended =
          system::endingAfterFiles(system::judgeEnding("completed", system_->stats()), files);
      run = system::runJson(*system_, files, "the Python frames", ended);
    }
    util::writeTextAtomic(out / "run.json", run.dump(2) + "\n");
    files.written.push_back("run.json");
    if (!files.errors.empty()) throw Error("save: " + files.errors.front());
    py::list names;
    for (const std::string& n : files.written) names.append(n);
    return names;
  }

  py::array_t<double> trajectory() const {
    const data::Trajectory& t = system_->trajectory();
    py::array_t<double> out({static_cast<py::ssize_t>(t.size()), static_cast<py::ssize_t>(8)});
    auto a = out.mutable_unchecked<2>();
    for (std::size_t i = 0; i < t.size(); ++i) {
      const Eigen::Quaterniond q = t[i].T_w_c.quaternion();
      const Eigen::Vector3d p = t[i].T_w_c.translation();
      const double row[8] = {t[i].timestamp_s, p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
      for (int k = 0; k < 8; ++k) a(static_cast<py::ssize_t>(i), k) = row[k];
    }
    return out;
  }

  py::list keyframes() const {
    py::list out;
    const auto poses = system_->keyframePoses();
    for (const auto& [id, S] : poses) {
      py::dict kf;
      kf["id"] = id;
      kf["pose"] = matrix4(S.toSE3());
      kf["scale"] = S.scale();  // world units per depth unit (1 for a metric map)
      if (const auto k = system_->keyframes().find(id)) {
        kf["frame_index"] = k->frame_index;
        if (!k->final_depth_m.empty()) {
          kf["depth"] = image(k->final_depth_m);
          kf["network_depth"] = image(k->network_depth_m);
        }
      }
      out.append(kf);
    }
    return out;
  }

  // The latest global model the system reported (the final one after finish(); while the run goes, with
  // global_model.live, the live one), or None: positions (N x 3 float32, world), colours (N x 3 uint8 RGB),
  // labels (N int32, -1 none; with semantics) and class_names, final, keyframes.
  py::object model() const {
    std::shared_ptr<const publish::ModelReport> m = model_sink_.latest();
    if (!m) return py::none();
    const auto n = static_cast<py::ssize_t>(m->positions_w.size());
    py::array_t<float> positions({n, static_cast<py::ssize_t>(3)});
    py::array_t<std::uint8_t> colours({n, static_cast<py::ssize_t>(3)});
    auto p = positions.mutable_unchecked<2>();
    auto c = colours.mutable_unchecked<2>();
    for (py::ssize_t i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) {
        p(i, k) = m->positions_w[static_cast<std::size_t>(i)][k];
        c(i, k) = m->colours_bgr[static_cast<std::size_t>(i)][2 - k];
      }
    py::dict d;
    d["positions"] = positions;
    d["colours"] = colours;
    d["final"] = m->final;
    d["keyframes"] = m->keyframe_ids;
    if (!m->labels.empty()) {
      py::array_t<std::int32_t> labels(n);
      auto l = labels.mutable_unchecked<1>();
      for (py::ssize_t i = 0; i < n; ++i) l(i) = m->labels[static_cast<std::size_t>(i)];
      d["labels"] = labels;
      d["class_names"] = m->class_names;
    }
    return d;
  }

  std::string mode() const { return system_->mode(); }
  py::dict stats() const {
    const auto& s = system_->stats();
    py::dict d;
    d["frames"] = s.frames;
    d["keyframes"] = s.keyframes;
    d["lost_frames"] = s.lost_frames;
    d["relocalisations"] = s.relocalisations;
    d["reinitialisations"] = s.reinitialisations;
    return d;
  }

 private:
  // uint16 (value / depth_factor metres, 65535 = none: as the dataset readers take it) or float32 metres.
  static cv::Mat depthImage(const py::object& obj, double depth_factor, int rows, int cols) {
    const py::array a = py::array::ensure(obj);
    if (!a || a.ndim() != 2 || a.shape(0) != rows || a.shape(1) != cols)
      throw Error("track: the depth image must be an H x W array of the colour image's size");
    cv::Mat depth_m;
    if (py::isinstance<py::array_t<std::uint16_t>>(a)) {
      const auto u = py::array_t<std::uint16_t, py::array::c_style | py::array::forcecast>::ensure(a);
      const cv::Mat raw(rows, cols, CV_16UC1, const_cast<std::uint16_t*>(u.data()));
      const cv::Mat invalid = raw == 65535;
      raw.convertTo(depth_m, CV_32F, 1.0 / depth_factor);
      depth_m.setTo(0.0f, invalid);
    } else {
      const auto f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
      depth_m = cv::Mat(rows, cols, CV_32FC1, const_cast<float*>(f.data())).clone();
      cv::patchNaNs(depth_m, 0.0);
      cv::max(depth_m, 0.0, depth_m);
    }
    return depth_m;
  }

  // Keeps the latest model report (the system calls it on the thread that tracks or finishes).
  class ModelSink : public publish::OutputSink {
   public:
    void onModel(const publish::ModelReport& r) override {
      auto copy = std::make_shared<const publish::ModelReport>(r);
      std::lock_guard<std::mutex> lock(mutex_);
      latest_ = std::move(copy);
    }
    std::shared_ptr<const publish::ModelReport> latest() const {
      std::lock_guard<std::mutex> lock(mutex_);
      return latest_;
    }

   private:
    mutable std::mutex mutex_;
    std::shared_ptr<const publish::ModelReport> latest_;
  };
  ModelSink model_sink_;  // before system_: the system reports to it until it goes
  std::unique_ptr<system::System> system_;
  bool with_depth_ = false, finished_ = false;
  int index_ = 0;
};

}  // namespace

PYBIND11_MODULE(cnnslam, m) {
  m.doc() = "cnnslam: dense monocular SLAM with CNN depth prediction (CNN-SLAM, CVPR 2017)";
  py::register_exception<Error>(m, "Error", PyExc_RuntimeError);
  py::class_<camera::PinholeCamera>(m, "Camera")
      .def(py::init([](int width, int height, double fx, double fy, double cx, double cy) {
             if (width <= 0 || height <= 0 || !(fx > 0) || !(fy > 0))
               throw Error("Camera: width, height, fx and fy must be positive");
             return camera::PinholeCamera(width, height, fx, fy, cx, cy);
           }),
           py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"))
      .def_property_readonly("width", &camera::PinholeCamera::width)
      .def_property_readonly("height", &camera::PinholeCamera::height)
      .def_property_readonly("fx", &camera::PinholeCamera::fx)
      .def_property_readonly("fy", &camera::PinholeCamera::fy)
      .def_property_readonly("cx", &camera::PinholeCamera::cx)
      .def_property_readonly("cy", &camera::PinholeCamera::cy);
  py::class_<PySystem>(m, "System")
      .def(py::init<const camera::PinholeCamera&, const py::object&, bool, bool>(), py::arg("camera"),
           py::arg("config") = py::none(), py::arg("sequential") = false, py::arg("with_depth") = false,
           "config: a YAML file's path or a dict of its keys (cnnslam config --dump); the defaults of cnnslam run. "
           "with_depth: every frame comes with a depth image (depth_source 'sensor' or 'simulated')")
      .def("track", &PySystem::track, py::arg("image"), py::arg("timestamp"), py::arg("depth") = py::none(),
           py::arg("depth_factor") = 5000.0,
           "Tracks one H x W x 3 uint8 BGR image (and its depth: uint16 / depth_factor metres, or float32 metres); "
           "its 4x4 camera-to-world pose, or None when the frame is lost")
      .def("finish", &PySystem::finish, "Ends the run: the last key-frame, the pose graph, the global model")
      .def("save", &PySystem::save, py::arg("folder"), py::arg("overwrite") = false,
           "After finish(): writes what `cnnslam run --out` writes (trajectory.txt, trajectory_odometry.txt, "
           "keyframes.txt, map.ply and the model's other files, trajectory.svg, run.json) into folder; their names. "
           "A folder holding files is refused unless overwrite")
      .def("trajectory", &PySystem::trajectory, "After finish(): N x 8 rows t tx ty tz qx qy qz qw (after the pose graph)")
      .def("keyframes", &PySystem::keyframes, "After finish(): per key-frame a dict: id, pose (4x4), scale, depth")
      .def("model", &PySystem::model,
           "The latest global model the system reported, or None: a dict of positions (N x 3 float32), colours "
           "(N x 3 uint8 RGB), final, keyframes, and labels / class_names with semantics. After finish() the final "
           "model (map.ply's points); while the run goes, with config global_model.live, the model fused again "
           "after each optimisation")
      .def_property_readonly("mode", &PySystem::mode)
      .def("stats", &PySystem::stats);
}
