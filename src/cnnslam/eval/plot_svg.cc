#include "cnnslam/eval/plot_svg.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "cnnslam/util/atomic_file.h"

namespace cnnslam::eval {

namespace {
constexpr double kWidth = 820, kHeight = 640;
constexpr double kLeft = 80, kRight = 130, kTop = 50, kBottom = 60;  // margins around the plot area

std::string num(double v, int decimals = 2) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string escapeXml(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// Blue (low error) through cyan, green and yellow to red (high error): a hue sweep, easy to read on white.
std::string colourFor(double u) {
  u = std::clamp(u, 0.0, 1.0);
  const double hue = (1.0 - u) * 240.0;  // degrees
  const double h = hue / 60.0;
  const double x = 1.0 - std::abs(std::fmod(h, 2.0) - 1.0);
  std::array<double, 3> rgb{};
  if (h < 1)
    rgb = {1, x, 0};
  else if (h < 2)
    rgb = {x, 1, 0};
  else if (h < 3)
    rgb = {0, 1, x};
  else
    rgb = {0, x, 1};
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(std::lround(rgb[0] * 215)),
                static_cast<int>(std::lround(rgb[1] * 215)), static_cast<int>(std::lround(rgb[2] * 215)));
  return buf;
}

// A round tick step (1, 2 or 5 times a power of ten) giving about `target` ticks over `range`.
double niceStep(double range, int target) {
  const double raw = range / target;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10.0 * p;
}

int decimalsFor(double step) { return std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9))); }
}  // namespace

std::pair<int, int> topViewAxes(const data::Trajectory& gt) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& p : gt) {
    lo = lo.cwiseMin(p.T_w_c.translation());
    hi = hi.cwiseMax(p.T_w_c.translation());
  }
  if (gt.empty()) return {0, 2};
  const Eigen::Vector3d extent = hi - lo;
  int smallest = 0;
  for (int k = 1; k < 3; ++k)
    if (extent[k] < extent[smallest]) smallest = k;
  // Drop the axis of least extent; ties keep x-z (the floor plane of a y-down camera world).
  if (extent[1] <= extent[smallest]) smallest = 1;
  std::array<int, 2> axes{};
  int n = 0;
  for (int k = 0; k < 3; ++k)
    if (k != smallest) axes[static_cast<std::size_t>(n++)] = k;
  return {axes[0], axes[1]};
}

std::string trajectoryPlotSvg(const AteResult& ate, const data::Trajectory& gt, const std::string& title) {
  // Without ground truth the estimate alone decides the view.
  data::Trajectory est_only;
  if (gt.empty())
    for (const auto& p : ate.est_positions_aligned) est_only.push_back({0.0, geometry::SE3(Eigen::Quaterniond::Identity(), p)});
  const auto [ax, ay] = topViewAxes(gt.empty() ? est_only : gt);
  const bool with_gt = !gt.empty();
  const char* names = "xyz";

  // Bounds over everything drawn, with equal scale on both axes so shapes are not distorted.
  double min_a = std::numeric_limits<double>::infinity(), max_a = -min_a, min_b = min_a, max_b = -min_a;
  auto extend = [&](const Eigen::Vector3d& p) {
    min_a = std::min(min_a, p[ax]);
    max_a = std::max(max_a, p[ax]);
    min_b = std::min(min_b, p[ay]);
    max_b = std::max(max_b, p[ay]);
  };
  for (const auto& p : gt) extend(p.T_w_c.translation());
  for (const auto& p : ate.est_positions_aligned) extend(p);
  if (!std::isfinite(min_a)) min_a = max_a = min_b = max_b = 0.0;
  const double pad = 0.05 * std::max({max_a - min_a, max_b - min_b, 1e-3});
  min_a -= pad, max_a += pad, min_b -= pad, max_b += pad;
  const double plot_w = kWidth - kLeft - kRight, plot_h = kHeight - kTop - kBottom;
  const double px_per_m = std::min(plot_w / (max_a - min_a), plot_h / (max_b - min_b));
  // Centre the (equal-scale) data range in the plot area.
  const double mid_a = 0.5 * (min_a + max_a), mid_b = 0.5 * (min_b + max_b);
  min_a = mid_a - 0.5 * plot_w / px_per_m, max_a = mid_a + 0.5 * plot_w / px_per_m;
  min_b = mid_b - 0.5 * plot_h / px_per_m, max_b = mid_b + 0.5 * plot_h / px_per_m;
  auto sx = [&](double a) { return kLeft + (a - min_a) * px_per_m; };
  auto sy = [&](double b) { return kTop + plot_h - (b - min_b) * px_per_m; };  // up is +b

  std::ostringstream o;
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kWidth << "\" height=\"" << kHeight
    << "\" viewBox=\"0 0 " << kWidth << " " << kHeight << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    << "<text x=\"" << kWidth / 2 << "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">" << escapeXml(title)
    << "</text>\n";

  // Grid, ticks and labels.
  const double step = niceStep(std::max(max_a - min_a, max_b - min_b), 8);
  const int dec = decimalsFor(step);
  o << "<g stroke=\"#e4e4e4\" stroke-width=\"1\">\n";
  for (double a = std::ceil(min_a / step) * step; a <= max_a; a += step)
    o << "<line x1=\"" << num(sx(a)) << "\" y1=\"" << kTop << "\" x2=\"" << num(sx(a)) << "\" y2=\"" << kTop + plot_h
      << "\"/>\n";
  for (double b = std::ceil(min_b / step) * step; b <= max_b; b += step)
    o << "<line x1=\"" << kLeft << "\" y1=\"" << num(sy(b)) << "\" x2=\"" << kLeft + plot_w << "\" y2=\"" << num(sy(b))
      << "\"/>\n";
  o << "</g>\n<g fill=\"#333\">\n";
  for (double a = std::ceil(min_a / step) * step; a <= max_a; a += step)
    o << "<text x=\"" << num(sx(a)) << "\" y=\"" << kTop + plot_h + 16 << "\" text-anchor=\"middle\">"
      << num(std::abs(a) < 1e-12 ? 0.0 : a, dec) << "</text>\n";
  for (double b = std::ceil(min_b / step) * step; b <= max_b; b += step)
    o << "<text x=\"" << kLeft - 6 << "\" y=\"" << num(sy(b) + 4) << "\" text-anchor=\"end\">"
      << num(std::abs(b) < 1e-12 ? 0.0 : b, dec) << "</text>\n";
  o << "<text x=\"" << kLeft + plot_w / 2 << "\" y=\"" << kHeight - 18 << "\" text-anchor=\"middle\">" << names[ax]
    << " [m]</text>\n"
    << "<text transform=\"translate(22 " << kTop + plot_h / 2 << ") rotate(-90)\" text-anchor=\"middle\">" << names[ay]
    << " [m]</text>\n</g>\n"
    << "<rect x=\"" << kLeft << "\" y=\"" << kTop << "\" width=\"" << plot_w << "\" height=\"" << plot_h
    << "\" fill=\"none\" stroke=\"#888\"/>\n";

  // Ground truth.
  o << "<polyline fill=\"none\" stroke=\"#9a9a9a\" stroke-width=\"2\" points=\"";
  for (const auto& p : gt) o << num(sx(p.T_w_c.translation()[ax])) << "," << num(sy(p.T_w_c.translation()[ay])) << " ";
  o << "\"/>\n";

  // Estimate: one segment per consecutive pair, coloured by the mean error of its ends.
  const double e_lo = ate.error_m.count ? ate.error_m.min : 0.0;
  const double e_hi = ate.error_m.count ? ate.error_m.max : 0.0;
  const double e_span = e_hi - e_lo > 1e-12 ? e_hi - e_lo : 1.0;
  const auto& est = ate.est_positions_aligned;
  o << "<g stroke-width=\"2\" stroke-linecap=\"round\">\n";
  for (std::size_t k = 0; k + 1 < est.size(); ++k) {
    const double e = 0.5 * (ate.pose_errors_m[k] + ate.pose_errors_m[k + 1]);
    o << "<line x1=\"" << num(sx(est[k][ax])) << "\" y1=\"" << num(sy(est[k][ay])) << "\" x2=\""
      << num(sx(est[k + 1][ax])) << "\" y2=\"" << num(sy(est[k + 1][ay])) << "\" stroke=\""
      << colourFor((e - e_lo) / e_span) << "\"/>\n";
  }
  if (est.size() == 1)
    o << "<circle cx=\"" << num(sx(est[0][ax])) << "\" cy=\"" << num(sy(est[0][ay])) << "\" r=\"3\" fill=\""
      << colourFor(0.0) << "\"/>\n";
  o << "</g>\n";

  if (!with_gt) {
    // The estimate alone: no errors to colour by, so no colour bar.
    const double lx = kLeft + 10, ly = kTop + 16;
    o << "<text x=\"" << lx << "\" y=\"" << ly << "\">estimate (no ground truth; not aligned)</text>\n</svg>\n";
    return o.str();
  }

  // Colour bar, high errors at the top.
  const double bar_x = kWidth - kRight + 30, bar_w = 16, bar_y = kTop + 30, bar_h = plot_h - 60;
  o << "<defs><linearGradient id=\"errbar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">\n";
  for (int k = 0; k <= 10; ++k)
    o << "<stop offset=\"" << num(k / 10.0) << "\" stop-color=\"" << colourFor(k / 10.0) << "\"/>\n";
  o << "</linearGradient></defs>\n"
    << "<rect x=\"" << bar_x << "\" y=\"" << bar_y << "\" width=\"" << bar_w << "\" height=\"" << bar_h
    << "\" fill=\"url(#errbar)\" stroke=\"#888\"/>\n"
    << "<text x=\"" << bar_x + bar_w / 2 << "\" y=\"" << bar_y - 12 << "\" text-anchor=\"middle\">error [m]</text>\n";
  for (int k = 0; k <= 4; ++k) {
    const double u = k / 4.0;
    o << "<text x=\"" << bar_x + bar_w + 5 << "\" y=\"" << num(bar_y + bar_h * (1.0 - u) + 4) << "\">"
      << num(e_lo + u * (e_hi - e_lo), 3) << "</text>\n";
  }

  // Legend.
  const double lx = kLeft + 10, ly = kTop + 16;
  o << "<rect x=\"" << lx - 6 << "\" y=\"" << ly - 12 << "\" width=\"210\" height=\"40\" fill=\"white\" "
    << "fill-opacity=\"0.85\" stroke=\"#ccc\"/>\n"
    << "<line x1=\"" << lx << "\" y1=\"" << ly - 4 << "\" x2=\"" << lx + 24 << "\" y2=\"" << ly - 4
    << "\" stroke=\"#9a9a9a\" stroke-width=\"2\"/>\n"
    << "<text x=\"" << lx + 30 << "\" y=\"" << ly << "\">ground truth</text>\n"
    << "<line x1=\"" << lx << "\" y1=\"" << ly + 14 << "\" x2=\"" << lx + 24 << "\" y2=\"" << ly + 14 << "\" stroke=\""
    << colourFor(0.5) << "\" stroke-width=\"2\"/>\n"
    << "<text x=\"" << lx + 30 << "\" y=\"" << ly + 18 << "\">estimate (" << toString(ate.alignment)
    << " aligned)</text>\n"
    << "</svg>\n";
  return o.str();
}

std::string trajectoryPlotSvg(const data::Trajectory& estimate, const std::string& title) {
  AteResult alone;
  alone.alignment = Alignment::None;
  for (const auto& p : estimate) {
    alone.est_positions_aligned.push_back(p.T_w_c.translation());
    alone.pose_errors_m.push_back(0.0);
  }
  return trajectoryPlotSvg(alone, {}, title);
}

void writeTrajectoryPlotSvg(const std::filesystem::path& path, const AteResult& ate, const data::Trajectory& gt,
                            const std::string& title) {
  util::writeTextAtomic(path, trajectoryPlotSvg(ate, gt, title));
}

}  // namespace cnnslam::eval
