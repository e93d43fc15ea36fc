#pragma once
// Short human-readable tables of evaluation results, for the terminal.
#include <string>
#include <vector>

#include "cnnslam/eval/ate.h"
#include "cnnslam/eval/depth_metrics.h"
#include "cnnslam/eval/rpe.h"

namespace cnnslam::eval {

// One row an alignment: matched poses, RMSE / mean / median / std / min / max in metres, scale.
std::string formatAteTable(const std::vector<AteResult>& results);
std::string formatRpeTable(const RpeResult& result);
// `label` names the row (a file name, or "all frames").
std::string formatDepthTable(const std::vector<std::pair<std::string, DepthMetrics>>& rows);

}  // namespace cnnslam::eval
