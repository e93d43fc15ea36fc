#pragma once
// A triangle mesh of the global model (issue 17): every key-frame's depth, at its current pose, integrated
// into a truncated signed distance volume (Open3D's ScalableTSDFVolume, Curless & Levoy) and its zero
// surface extracted by marching cubes; vertices coloured by the key-frames, each labelled with the class of
// the nearest fused surfel. Written as map_mesh.ply.
#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include "cnnslam/map/global_model.h"
#include "cnnslam/map/model_ply.h"

namespace cnnslam::map {

struct MeshSettings {
  // Voxel edge, in the key-frames' sample spacings at their median depth, and the truncation distance in
  // voxels.
  double voxel_spacings = 2.0;
  double truncation_voxels = 5.0;
};

struct ModelMesh {
  std::vector<ModelPoint> vertices;  // position, normal, colour, class (label -1 where no surfel is near)
  std::vector<Eigen::Vector3i> triangles;
  double voxel_size = 0;  // map units
};

// `points`: the fused model (fuse()), for the vertices' classes; `sample_spacing` the key-frames' median
// sample spacing (ModelStats). An empty model gives an empty mesh.
ModelMesh buildMesh(const GlobalModel& model, const std::vector<ModelPoint>& points, double sample_spacing,
                    const MeshSettings& settings = {});

// Binary little-endian PLY: the vertices as writeModelPly writes points, then `face` (uchar count, int
// indices). Written to a temporary name and renamed.
void writeMeshPly(const std::filesystem::path& path, const ModelMesh& mesh, PlyColour colour,
                  const std::vector<cv::Vec3b>& palette_bgr = {});

}  // namespace cnnslam::map
