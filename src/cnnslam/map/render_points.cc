#include "cnnslam/map/render_points.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace cnnslam::map {

cv::Mat renderPoints(const std::vector<ModelPoint>& points, const ViewSettings& v) {
  cv::Mat image(v.height, v.width, CV_8UC3, cv::Scalar::all(0));
  if (points.empty()) return image;
  // Robust centre and radius: the median per axis, and the 90th percentile distance from it.
  std::vector<float> xs, ys, zs;
  for (const auto& p : points) {
    xs.push_back(p.position_w.x());
    ys.push_back(p.position_w.y());
    zs.push_back(p.position_w.z());
  }
  auto median = [](std::vector<float> a) {
    std::nth_element(a.begin(), a.begin() + static_cast<long>(a.size() / 2), a.end());
    return a[a.size() / 2];
  };
  const Eigen::Vector3d centre(median(xs), median(ys), median(zs));
  std::vector<float> dist;
  for (const auto& p : points) dist.push_back(static_cast<float>((p.position_w.cast<double>() - centre).norm()));
  std::nth_element(dist.begin(), dist.begin() + static_cast<long>(dist.size() * 9 / 10), dist.end());
  const double radius = std::max(1e-6f, dist[dist.size() * 9 / 10]);

  // The camera: on a sphere around the centre; "up" is the world's -y (cameras have y down).
  const double az = v.azimuth_deg * M_PI / 180, el = v.elevation_deg * M_PI / 180;
  const Eigen::Vector3d up(0, -1, 0);
  // eye -> centre; looking down from above means moving along +y (down) from an eye above (-y) the centre.
  const Eigen::Vector3d dir(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
  const Eigen::Vector3d eye = centre - dir * radius * v.distance_factor;
  const Eigen::Vector3d z = dir.normalized();
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  const double f = 0.5 * v.width / std::tan(30 * M_PI / 180);  // 60 degrees horizontal field of view
  cv::Mat zbuf(v.height, v.width, CV_32F, cv::Scalar(1e30f));
  const int r = std::max(0, v.point_px / 2);
  for (const auto& p : points) {
    const Eigen::Vector3d d = p.position_w.cast<double>() - eye;
    const double cz = d.dot(z);
    if (cz <= 1e-3 * radius) continue;  // behind or at the eye
    const double uf = f * d.dot(x) / cz + 0.5 * v.width, wf = f * d.dot(y) / cz + 0.5 * v.height;
    if (!(std::abs(uf) < 1e6 && std::abs(wf) < 1e6)) continue;
    const int u = static_cast<int>(std::lround(uf)), w = static_cast<int>(std::lround(wf));
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        const int uu = u + dx, ww = w + dy;
        if (uu < 0 || ww < 0 || uu >= v.width || ww >= v.height) continue;
        float& zb = zbuf.at<float>(ww, uu);
        if (cz >= zb) continue;
        zb = static_cast<float>(cz);
        image.at<cv::Vec3b>(ww, uu) = p.colour_bgr;
      }
  }
  return image;
}

}  // namespace cnnslam::map
