#pragma once
// The global model as binary little-endian PLY (what MeshLab, CloudCompare and Open3D read):
// x y z (float), nx ny nz (float), red green blue (uchar), confidence (float), class (int, -1 = none).
// Written to a temporary name and renamed, so a failure leaves any earlier file intact.
#include <filesystem>
#include <vector>

#include <opencv2/core/types.hpp>

#include "cnnslam/map/global_model.h"

namespace cnnslam::map {

enum class PlyColour {
  Image,  // the key-frames' colour
  Class   // the class's palette colour (map_semantic.ply); points without a class are grey, and classes
          // drawn black (background / void) dark grey
};

void writeModelPly(const std::filesystem::path& path, const std::vector<ModelPoint>& points, PlyColour colour,
                   const std::vector<cv::Vec3b>& palette_bgr = {});

// Reads what writeModelPly writes (for tests and the viewer), and the vertices of what writeMeshPly writes.
// Throws cnnslam::Error naming the file on any other layout or a truncated file.
std::vector<ModelPoint> readModelPly(const std::filesystem::path& path);

}  // namespace cnnslam::map
