#pragma once
// Summary statistics of a set of errors, with the conventions of evaluate_ate.py and evo: `stddev` is the
// population standard deviation (numpy.std) and `median` averages the two middle values of an even count
// (numpy.median), so printed numbers agree with theirs digit for digit.
#include <cstddef>
#include <nlohmann/json_fwd.hpp>
#include <vector>

namespace cnnslam::eval {

struct ErrorStats {
  std::size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double stddev = 0.0;
  double min = 0.0;
  double max = 0.0;

  nlohmann::json toJson() const;
};

// All zeros (count 0) for an empty input.
ErrorStats computeErrorStats(const std::vector<double>& values);

// The value at rank floor(q * (n - 1)) of the sorted values (q in [0, 1]), for timing and quality summaries;
// 0 for an empty input.
double percentile(std::vector<double> values, double q);

}  // namespace cnnslam::eval
