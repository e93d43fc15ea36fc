// `cnnslam eval`'s evaluations on files (see file_reports.h).
#include "cnnslam/eval/file_reports.h"

#include "cnnslam/eval/ate.h"
#include "cnnslam/eval/depth_files.h"
#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/eval/plot_svg.h"
#include "cnnslam/eval/report.h"
#include "cnnslam/eval/rpe.h"
#include "cnnslam/io/trajectory_tum.h"
#include "cnnslam/util/error.h"
#include "cnnslam/util/text.h"

namespace cnnslam::eval {

FileReport evaluateAteFiles(const AteFileSettings& a) {
  const data::Trajectory gt = io::readTrajectoryTum(a.gt);
  const data::Trajectory est = io::readTrajectoryTum(a.est);
  std::vector<Alignment> alignments;
  if (a.align == "all")
    alignments = {Alignment::None, Alignment::SE3, Alignment::Sim3};
  else
    alignments = {parseAlignment(a.align)};

  std::vector<AteResult> results;
  for (Alignment al : alignments) results.push_back(computeAte(gt, est, {al, a.max_dt_s}, a.gt, a.est));
  FileReport report;
  report.printed = formatAteTable(results);
  report.json = {{"gt", a.gt}, {"est", a.est}, {"max_dt_s", a.max_dt_s}, {"results", nlohmann::json::object()}};
  for (const auto& r : results) report.json["results"][toString(r.alignment)] = r.toJson(true);
  if (a.plot) {
    const AteResult& shown = results.back();
    report.plot_svg = trajectoryPlotSvg(shown, gt,
                                        util::formatf("ATE %s: RMSE %.4f m over %zu poses",
                                                      toString(shown.alignment).c_str(), shown.error_m.rmse,
                                                      shown.num_matched));
  }
  return report;
}

FileReport evaluateRpeFiles(const RpeFileSettings& a) {
  const data::Trajectory gt = io::readTrajectoryTum(a.gt);
  const data::Trajectory est = io::readTrajectoryTum(a.est);
  RpeOptions o;
  o.delta = a.delta;
  o.unit = parseDeltaUnit(a.unit);
  o.scale = a.scale;
  o.form = a.form == "tum-script" ? RpeErrorForm::TumScript : RpeErrorForm::Paper;
  if (a.correct_scale) o.scale = computeAte(gt, est, {Alignment::Sim3, a.max_dt_s}, a.gt, a.est).transform.scale;
  const RpeResult r = computeRpe(gt, est, o, a.gt, a.est);
  FileReport report;
  report.printed = formatRpeTable(r);
  report.json = r.toJson(true);
  report.json["gt"] = a.gt;
  report.json["est"] = a.est;
  return report;
}

FileReport evaluateDepthFileSet(const DepthFileSettings& a) {
  const bool folders = !a.gt_dir.empty() || !a.est_dir.empty();
  const bool files = !a.gt.empty() || !a.est.empty();
  if (folders == files) throw Error("eval depth: give either --gt and --est, or --gt-dir and --est-dir");
  if (folders && (a.gt_dir.empty() || a.est_dir.empty())) throw Error("eval depth: give both --gt-dir and --est-dir");
  if (files && (a.gt.empty() || a.est.empty())) throw Error("eval depth: give both --gt and --est");
  if (!(a.gt_scale > 0) || !(a.est_scale > 0)) throw Error("eval depth: depth scales must be positive");

  const std::vector<DepthFilePair> pairs =
      folders ? matchDepthFolders(a.gt_dir, a.est_dir) : std::vector<DepthFilePair>{{a.gt, a.est}};
  DepthMetricsOptions o;
  o.relative_threshold = a.threshold;
  o.median_scale = a.median_scale;
  DepthFileEvaluation ev = evaluateDepthFiles(pairs, o, a.gt_scale, a.est_scale);
  FileReport report;
  report.warnings = ev.warnings;
  const DepthMetricsAccumulator& acc = ev.total;
  if (!folders || a.per_frame) report.printed = formatDepthTable(ev.rows);
  if (folders) {
    const DepthMetrics& t = acc.total();
    std::string& p = report.printed;
    util::appendf(p, "%zu frames; pixel-weighted: correct %.2f %%, density %.2f %%, abs_rel %.4f, rmse %.4f m\n",
                  acc.frames(), 100.0 * t.correctShare(), 100.0 * t.density(), t.absRel(), t.rmseM());
    util::appendf(p, "%zu frames; frame mean:     correct %.2f %%, density %.2f %%, abs_rel %.4f, rmse %.4f m\n",
                  acc.frames(), 100.0 * acc.meanCorrectShare(), 100.0 * acc.meanDensity(), acc.meanAbsRel(),
                  acc.meanRmseM());
  }
  report.json = {{"metric", "depth"},      {"relative_threshold", a.threshold}, {"median_scale", a.median_scale},
                 {"gt_scale", a.gt_scale}, {"est_scale", a.est_scale},          {"frames", std::move(ev.frames)},
                 {"summary", acc.toJson()}};
  return report;
}

}  // namespace cnnslam::eval
