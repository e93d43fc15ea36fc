#include "cnnslam/map/model_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>

namespace cnnslam::map {

namespace {
// Nearest fused surfel within `radius` of a point, by a hash grid of that cell size.
class NearestPoint {
 public:
  NearestPoint(const std::vector<ModelPoint>& points, double radius) : points_(points), cell_(radius) {
    for (std::size_t i = 0; i < points.size(); ++i) grid_[key(points[i].position_w, 0, 0, 0)].push_back(static_cast<int>(i));
  }
  int find(const Eigen::Vector3f& p) const {
    int best = -1;
    double best_d2 = cell_ * cell_;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = grid_.find(key(p, dx, dy, dz));
          if (it == grid_.end()) continue;
          for (int i : it->second) {
            const double d2 = (points_[static_cast<std::size_t>(i)].position_w - p).squaredNorm();
            if (d2 < best_d2) {
              best_d2 = d2;
              best = i;
            }
          }
        }
    return best;
  }

 private:
  std::uint64_t key(const Eigen::Vector3f& p, int dx, int dy, int dz) const {
    return gridCellKey(p, static_cast<float>(cell_), dx, dy, dz);
  }
  const std::vector<ModelPoint>& points_;
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<int>> grid_;
};
}  // namespace

ModelMesh buildMesh(const GlobalModel& model, const std::vector<ModelPoint>& points, double sample_spacing,
                    const MeshSettings& settings) {
  ModelMesh mesh;
  if (points.empty() || !(sample_spacing > 0) || !std::isfinite(sample_spacing)) return mesh;
  const double voxel = settings.voxel_spacings * sample_spacing;
  mesh.voxel_size = voxel;
  namespace o3i = open3d::pipelines::integration;
  o3i::ScalableTSDFVolume volume(voxel, settings.truncation_voxels * voxel, o3i::TSDFVolumeColorType::RGB8, 16, 1);
  open3d::geometry::Image depth, colour;
  model.forEachKeyframe([&](int, const KeyframeGeometry& kf, std::span<const KeyframeSample> samples) {
    const int gw = kf.grid_width, gh = kf.grid_height;
    const double scale = kf.S_w_kf.scale();
    if (gw <= 0 || gh <= 0 || samples.empty() || !(scale > 0) || !std::isfinite(scale)) return;
    // The samples are the key-frame's image every stride-th pixel: a depth image of the sample grid, in
    // world units (the key-frame's depth times its scale), with the grid's intrinsics.
    depth.Prepare(gw, gh, 1, 4);
    colour.Prepare(gw, gh, 3, 1);
    std::fill(depth.data_.begin(), depth.data_.end(), std::uint8_t{0});
    std::fill(colour.data_.begin(), colour.data_.end(), std::uint8_t{0});
    const Eigen::Vector4f& k = kf.grid_intrinsics;
    for (const KeyframeSample& s : samples) {
      const Eigen::Vector3f& p = s.p_kf;
      // Open3D's cell (u, v) holds what projects to [u - 0.5, u + 0.5): the sample's own grid position.
      int u = 0, v = 0;
      if (!kf.cellOf(p, u, v)) continue;
      const float z = static_cast<float>(p.z() * scale);
      if (!std::isfinite(z)) continue;
      *depth.PointerAt<float>(u, v) = z;
      for (int c = 0; c < 3; ++c) *colour.PointerAt<std::uint8_t>(u, v, c) = s.colour[2 - c];  // BGR -> RGB
    }
    const open3d::camera::PinholeCameraIntrinsic intrinsic(gw, gh, k[0], k[1], k[2], k[3]);
    Eigen::Matrix4d T_w_c = Eigen::Matrix4d::Identity();
    T_w_c.topLeftCorner<3, 3>() = kf.S_w_kf.rotationMatrix();
    T_w_c.topRightCorner<3, 1>() = kf.S_w_kf.translation();
    const Eigen::Matrix4d T_c_w = T_w_c.inverse();
    if (!T_c_w.allFinite()) return;
    volume.Integrate(open3d::geometry::RGBDImage(colour, depth), intrinsic, T_c_w);
  });
  const auto o3d_mesh = volume.ExtractTriangleMesh();
  if (!o3d_mesh || o3d_mesh->vertices_.empty()) return mesh;
  o3d_mesh->ComputeVertexNormals();
  const NearestPoint nearest(points, 2.0 * voxel);
  mesh.vertices.resize(o3d_mesh->vertices_.size());
  for (std::size_t i = 0; i < o3d_mesh->vertices_.size(); ++i) {
    ModelPoint& m = mesh.vertices[i];
    m.position_w = o3d_mesh->vertices_[i].cast<float>();
    if (i < o3d_mesh->vertex_normals_.size()) {
      m.normal_w = o3d_mesh->vertex_normals_[i].cast<float>();
      // Marching cubes orients triangles towards positive distance (free space, the cameras' side).
    }
    if (i < o3d_mesh->vertex_colors_.size()) {
      const Eigen::Vector3d& rgb = o3d_mesh->vertex_colors_[i];
      m.colour_bgr = cv::Vec3b(cv::saturate_cast<uchar>(255.0 * rgb.z()), cv::saturate_cast<uchar>(255.0 * rgb.y()),
                               cv::saturate_cast<uchar>(255.0 * rgb.x()));
    }
    const int near = nearest.find(m.position_w);
    if (near >= 0) {
      const ModelPoint& p = points[static_cast<std::size_t>(near)];
      m.label = p.label;
      m.label_probability = p.label_probability;
      m.confidence = p.confidence;
      m.observations = p.observations;
    }
  }
  mesh.triangles = o3d_mesh->triangles_;
  return mesh;
}

}  // namespace cnnslam::map
