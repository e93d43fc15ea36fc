#include "cnnslam/camera/undistorter.h"

#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/util/error.h"

namespace cnnslam::camera {
namespace {
bool near(double a, double b) { return std::abs(a - b) < 1e-9; }
}  // namespace

Undistorter::Undistorter(const PinholeCamera& input, const PinholeCamera& output) : input_(input), output_(output) {
  const bool same_size = input.width() == output.width() && input.height() == output.height();
  const PinholeCamera scaled = input.scaled(output.width(), output.height());
  const bool same_k = near(scaled.fx(), output.fx()) && near(scaled.fy(), output.fy()) &&
                      near(scaled.cx(), output.cx()) && near(scaled.cy(), output.cy());
  if (!input.isDistorted() && same_k) {
    identity_ = same_size;
    resize_only_ = !same_size;
    return;
  }
  cv::Mat K_in(3, 3, CV_64F), K_out(3, 3, CV_64F);
  const Eigen::Matrix3d Ki = input.K(), Ko = output.K();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      K_in.at<double>(r, c) = Ki(r, c);
      K_out.at<double>(r, c) = Ko(r, c);
    }
  const auto d = input.distortion().asArray();
  cv::Mat dist(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) dist.at<double>(0, i) = d[i];
  cv::initUndistortRectifyMap(K_in, dist, cv::Mat(), K_out, cv::Size(output.width(), output.height()), CV_32FC1,
                              map1_, map2_);
}

Undistorter Undistorter::toResolution(const PinholeCamera& input, int width, int height) {
  return Undistorter(input, input.scaled(width, height).withoutDistortion());
}

void Undistorter::apply(const cv::Mat& image, cv::Mat& out, int interpolation) const {
  if (image.cols != input_.width() || image.rows != input_.height())
    throw Error("undistorter: image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                ", camera expects " + std::to_string(input_.width()) + "x" + std::to_string(input_.height()));
  if (identity_) {
    image.copyTo(out);
  } else if (resize_only_) {
    const bool shrink = output_.width() < input_.width();
    cv::resize(image, out, cv::Size(output_.width(), output_.height()), 0, 0,
               interpolation >= 0 ? interpolation : (shrink ? cv::INTER_AREA : cv::INTER_LINEAR));
  } else {
    cv::remap(image, out, map1_, map2_, interpolation >= 0 ? interpolation : cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  }
}

cv::Mat Undistorter::apply(const cv::Mat& image, int interpolation) const {
  cv::Mat out;
  apply(image, out, interpolation);
  return out;
}

}  // namespace cnnslam::camera
