// The networks alone, outside SLAM (see prediction_run.h).
#include "cnnslam/system/prediction_run.h"

#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/cnn/depth_predictor.h"
#include "cnnslam/cnn/segmenter.h"
#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/image/depth_colour.h"
#include "cnnslam/io/frame_source.h"
#include "cnnslam/io/image_io.h"
#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/text.h"

namespace cnnslam::system {
namespace fs = std::filesystem;

namespace {

void appendRow(std::string& s, const char* name, const eval::DepthMetricsAccumulator& a) {
  util::appendf(s, "%-22s %6zu %10.1f%% %9.1f%% %9.3f %9.3f\n", name, a.frames(), 100 * a.meanCorrectShare(),
                100 * a.meanDensity(), a.meanAbsRel(), a.meanRmseM());
}

}  // namespace

PredictionRun runPrediction(const PredictionSettings& a) {
  PredictionRun run;
  if (a.image.empty() == a.dataset.empty()) throw Error("predict: give either an IMAGE or --dataset PATH");
  if (a.every < 1) throw Error("predict: --every must be at least 1");
  const fs::path out(a.out);
  std::error_code ec;
  if (!fs::exists(out, ec) && fs::is_directory(out.parent_path().empty() ? "." : out.parent_path(), ec))
    fs::create_directory(out, ec);
  util::requireDirectory(out);

  cnn::OnnxOptions net_options;
  net_options.threads = a.threads;
  cnn::OnnxDepthPredictor depth_net(cnn::loadModelCard(cnn::resolveModelCardPath(a.model)), net_options);
  std::unique_ptr<cnn::OnnxSegmenter> segmenter;
  if (!a.segment.empty())
    segmenter =
        std::make_unique<cnn::OnnxSegmenter>(cnn::loadModelCard(cnn::resolveModelCardPath(a.segment)), net_options);
  const cnn::ModelCard& card = depth_net.card();
  spdlog::info("depth network {} ({} output{})", card.name, cnn::toString(card.output_kind),
               card.isMetric() ? ", metric" : ", nominal scale only");

  std::unique_ptr<io::Dataset> dataset;
  std::optional<camera::PinholeCamera> calib;
  if (!a.calib.empty() && a.dataset.empty()) {
    // A calibration without an image size (DROID-SLAM's) is for the image's size.
    calib = camera::loadCameraYaml(a.calib, [&] {
      const cv::Mat image = io::readColorImage(a.image);
      return std::optional<camera::ImageSize>(camera::ImageSize{image.cols, image.rows});
    });
  }
  if (!a.dataset.empty()) {
    io::DatasetOptions options;
    // The dataset reads the calibration, giving it its frames' size where the file has none.
    if (!a.calib.empty()) options.camera_yaml = a.calib;
    dataset = io::openDataset(a.dataset, options);
    spdlog::info("{}", dataset->describe());
  }

  eval::DepthMetricsAccumulator card_scale, best_scale;
  nlohmann::json frames = nlohmann::json::array();
  const size_t n = dataset ? dataset->size() : 1;
  int done = 0;
  for (size_t i = 0; i < n; i += a.every) {
    if (a.max_frames >= 0 && done >= a.max_frames) break;
    data::Frame frame;
    std::string stem;
    if (dataset) {
      frame = dataset->frame(i);
      char buf[32];
      std::snprintf(buf, sizeof buf, "frame-%06zu", i);
      stem = buf;
    } else {
      frame.image_bgr = io::readColorImage(a.image);
      stem = fs::path(a.image).stem().string();
    }
    camera::PinholeCamera cam;
    if (dataset) {
      cam = dataset->camera();
    } else if (calib) {
      cam = *calib;
      if (cam.width() != frame.image_bgr.cols || cam.height() != frame.image_bgr.rows)
        cam = cam.scaled(frame.image_bgr.cols, frame.image_bgr.rows);
    } else {
      // Without a calibration only relative output is meaningful; eq. 5 would use this guess.
      if (card.isMetric()) spdlog::warn("no --calib: assuming fx = image width for eq. 5");
      const int w = frame.image_bgr.cols, h = frame.image_bgr.rows;
      cam = camera::PinholeCamera(w, h, w, w, (w - 1) / 2.0, (h - 1) / 2.0);
    }
    const cnn::DepthPrediction p = depth_net.predict(frame.image_bgr, cam);
    io::writeDepthPng(out / (stem + ".depth.png"), p.depth_m, 5000.0);
    util::writeImageAtomic(out / (stem + ".depth_color.png"), image::colourDepth(p.depth_m));
    nlohmann::json fj{{"frame", stem}};
    if (segmenter) {
      const cnn::Segmentation s = segmenter->segment(frame.image_bgr);
      util::writeImageAtomic(out / (stem + ".labels.png"), s.labels);
      util::writeImageAtomic(out / (stem + ".overlay.png"),
                             cnn::overlayLabels(frame.image_bgr, s.labels, segmenter->paletteBgr()));
      nlohmann::json classes = nlohmann::json::object();
      std::vector<size_t> counts(segmenter->classNames().size(), 0);
      for (auto it = s.labels.begin<uchar>(); it != s.labels.end<uchar>(); ++it) ++counts[*it];
      for (size_t c = 0; c < counts.size(); ++c)
        if (counts[c] > 0) classes[segmenter->classNames()[c]] = double(counts[c]) / s.labels.total();
      fj["classes"] = classes;
    }
    if (frame.hasDepth()) {
      const eval::DepthMetrics m_card = eval::computeDepthMetrics(p.depth_m, frame.depth_m);
      eval::DepthMetricsOptions median;
      median.median_scale = true;
      const eval::DepthMetrics m_best = eval::computeDepthMetrics(p.depth_m, frame.depth_m, median);
      card_scale.add(m_card);
      best_scale.add(m_best);
      fj["card_scale"] = m_card.toJson();
      fj["best_scale"] = m_best.toJson();
    }
    frames.push_back(fj);
    ++done;
  }

  nlohmann::json report{{"model", card.name},
                        {"card", card.card_path.string()},
                        {"output_kind", cnn::toString(card.output_kind)},
                        {"metric", card.isMetric()},
                        {"frames", frames}};
  if (segmenter) report["segmenter"] = segmenter->card().name;
  if (card_scale.frames() > 0) {
    util::appendf(run.printed, "depth accuracy of %s over %zu frames (correct = within 10%% of ground truth)\n",
                  card.name.c_str(), card_scale.frames());
    util::appendf(run.printed, "%-22s %6s %11s %10s %9s %9s\n", "scale", "frames", "correct", "density", "abs-rel",
                  "rmse_m");
    appendRow(run.printed, card.isMetric() ? "card (metric, eq. 5)" : "card (nominal)", card_scale);
    appendRow(run.printed, "best per frame (bound)", best_scale);
    report["accuracy"] = {{"card_scale", card_scale.toJson()}, {"best_per_frame_scale", best_scale.toJson()}};
  }
  util::writeTextAtomic(out / "predict.json", report.dump(2) + "\n");
  run.frames = done;
  return run;
}

}  // namespace cnnslam::system
