#pragma once
// TUM RGB-D trajectory files: one pose a line, "timestamp tx ty tz qx qy qz qw", camera-to-world,
// '#' comments. This is what evaluate_ate.py, evo and the peers' outputs use.
#include <filesystem>
#include <string>

#include "cnnslam/data/trajectory.h"

namespace cnnslam::io {

// Throws cnnslam::Error naming the file and line for missing files, malformed lines, non-finite values,
// zero quaternions, and timestamps that are not strictly increasing (unsorted or duplicate).
data::Trajectory readTrajectoryTum(const std::filesystem::path& path);
// Parses TUM text already in memory; `source` names it in messages.
data::Trajectory parseTrajectoryTum(const std::string& text, const std::string& source);
// Writes atomically (temp file, rename). Throws cnnslam::Error if the folder is missing or not writable.
void writeTrajectoryTum(const std::filesystem::path& path, const data::Trajectory& trajectory,
                        const std::string& header_comment = "");
std::string formatTrajectoryTum(const data::Trajectory& trajectory, const std::string& header_comment = "");
// The pieces of it: the header (the comment, then the column line) and one pose's line, appended to `out`.
void appendTumHeader(std::string& out, const std::string& header_comment);
void appendTumLine(std::string& out, const data::StampedPose& pose);

}  // namespace cnnslam::io
