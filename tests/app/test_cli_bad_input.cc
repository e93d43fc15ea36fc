// The `cnnslam` program on bad input, end to end: missing or corrupt files, wrong sizes, NaNs, an empty sequence,
// malformed or unsorted lists, a missing output folder. Each must end with exit code 1 (not a signal) and exactly
// one line "cnnslam: error: <file>: <problem>" naming what is wrong; never a crash or a hang.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cnnslam/camera/camera_yaml.h"
#include "cnnslam/io/trajectory_tum.h"
#include "test_support.h"

namespace cnnslam {
namespace {
namespace fs = std::filesystem;
using test::CommandResult;
using test::runCli;
using test::TempDir;

// Shell-quoted path (appending, since GCC 12 warns falsely on "literal" + std::string here).
std::string q(const fs::path& p) {
  std::string s = "'";
  s += p.string();
  s += '\'';
  return s;
}

void writeText(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

std::string readText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

// The program ended on purpose (exit 1, not a signal or an abort) with exactly one error line, and that line
// contains every one of `expected` (the file and the problem).
void expectCleanError(const CommandResult& r, const std::vector<std::string>& expected) {
  EXPECT_LT(r.exit_code, 128) << "killed by a signal (crash):\n" << r.output;
  EXPECT_EQ(r.exit_code, 1) << r.output;
  std::vector<std::string> errors;
  for (const auto& line : lines(r.output))
    if (line.rfind("cnnslam: error:", 0) == 0) errors.push_back(line);
  ASSERT_EQ(errors.size(), 1u) << "expected one 'cnnslam: error:' line in:\n" << r.output;
  for (const auto& part : expected) EXPECT_NE(errors[0].find(part), std::string::npos) << errors[0];
  for (const char* crash : {"terminate called", "Segmentation fault", "Aborted", "core dumped"})
    EXPECT_EQ(r.output.find(crash), std::string::npos) << r.output;
}

// A small TUM RGB-D folder: 640x480 textured frames at 30 Hz, depth (2 m, 16-bit x5000) 2 ms later, ground truth
// at 100 Hz moving along x. Frame i is rgb/i.png and depth/i.png.
struct TumSpec {
  int frames = 3;
  bool depth = true;
  bool ground_truth = true;
};
double frameTime(int i) { return 10.0 + i / 30.0; }

fs::path makeTum(const fs::path& root, const TumSpec& spec = {}) {
  fs::create_directories(root / "rgb");
  if (spec.depth) fs::create_directories(root / "depth");
  cv::RNG rng(7);
  cv::Mat texture(480 + 40, 640 + 40, CV_8UC1);
  rng.fill(texture, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(texture, texture, cv::Size(7, 7), 2.0);
  std::string rgb = "# timestamp filename\n", depth = "# timestamp filename\n";
  const std::vector<int> fast = {cv::IMWRITE_PNG_COMPRESSION, 1};  // fast encoding: keeps the fixture cheap
  char line[128];
  for (int i = 0; i < spec.frames; ++i) {
    // One pixel of shift a frame, so consecutive frames differ as under a moving camera.
    cv::Mat grey = texture(cv::Rect(i, 0, 640, 480)).clone(), bgr;
    cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
    cv::imwrite((root / "rgb" / (std::to_string(i) + ".png")).string(), bgr, fast);
    std::snprintf(line, sizeof line, "%.6f rgb/%d.png\n", frameTime(i), i);
    rgb += line;
    if (spec.depth) {
      cv::imwrite((root / "depth" / (std::to_string(i) + ".png")).string(),
                  cv::Mat(480, 640, CV_16UC1, cv::Scalar(10000)), fast);
      std::snprintf(line, sizeof line, "%.6f depth/%d.png\n", frameTime(i) + 0.002, i);
      depth += line;
    }
  }
  writeText(root / "rgb.txt", rgb);
  if (spec.depth) writeText(root / "depth.txt", depth);
  if (spec.ground_truth) {
    data::Trajectory gt;
    const int n = static_cast<int>(spec.frames / 30.0 * 100) + 3;
    for (int k = 0; k <= n; ++k)
      gt.push_back({frameTime(0) - 0.01 + k * 0.01,
                    geometry::SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(k * 0.001, 0, 0))});
    io::writeTrajectoryTum(root / "groundtruth.txt", gt);
  }
  return root;
}

// Cuts a PNG in half: no IEND chunk any more.
void truncateFile(const fs::path& p) { fs::resize_file(p, fs::file_size(p) / 2); }

// ------------------------------------------------------------------------------------------------- info

TEST(CliInfo, NonexistentFolder) {
  TempDir dir("cnnslam_app");
  expectCleanError(runCli("info --dataset " + q(dir / "nope")), {(dir / "nope").string(), "does not exist"});
}

TEST(CliInfo, FileInsteadOfFolder) {
  TempDir dir("cnnslam_app");
  writeText(dir / "clip.mp4", "not a folder");
  expectCleanError(runCli("info --dataset " + q(dir / "clip.mp4")), {(dir / "clip.mp4").string(), "not a folder"});
}

TEST(CliInfo, EmptyFolderNeedsACameraFile) {
  TempDir dir("cnnslam_app");
  expectCleanError(runCli("info --dataset " + q(dir.path())), {dir.path().string(), "camera.yaml"});
}

TEST(CliInfo, ImageFolderWithoutImagesIsAnEmptySequence) {
  TempDir dir("cnnslam_app");
  camera::saveCameraYaml(dir / "camera.yaml", camera::PinholeCamera(64, 48, 50, 50, 31.5, 23.5));
  expectCleanError(runCli("info --dataset " + q(dir.path())), {dir.path().string(), "empty sequence"});
}

TEST(CliInfo, ValidTumFolderIsDescribed) {
  // The fixture itself is fine: the failures below come from what each test breaks.
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  const auto r = runCli("info --check --dataset " + q(root));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("3 frames"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("check: all 3 frames read"), std::string::npos) << r.output;
}

TEST(CliInfo, UnsortedTimestamps) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  writeText(root / "rgb.txt", "# list\n10.1 rgb/0.png\n10.0 rgb/1.png\n10.2 rgb/2.png\n");
  expectCleanError(runCli("info --dataset " + q(root)), {(root / "rgb.txt").string(), "line 3", "unsorted"});
}

TEST(CliInfo, DuplicateTimestamps) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  writeText(root / "depth.txt", "10.0 depth/0.png\n10.05 depth/1.png\n10.05 depth/2.png\n");
  expectCleanError(runCli("info --dataset " + q(root)), {(root / "depth.txt").string(), "line 3", "duplicate"});
}

TEST(CliInfo, EmptyRgbListIsAnEmptySequence) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  writeText(root / "rgb.txt", "");
  expectCleanError(runCli("info --dataset " + q(root)), {root.string(), "empty sequence"});
}

TEST(CliInfo, MalformedFileListLine) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  writeText(root / "rgb.txt", "10.0 rgb/0.png\nrgb/1.png\n");
  expectCleanError(runCli("info --dataset " + q(root)), {(root / "rgb.txt").string(), "line 2", "timestamp"});
}

TEST(CliInfo, MalformedGroundTruthLine) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  writeText(root / "groundtruth.txt", "# gt\n10.0 0 0 0 0 0 0 1\n10.1 0 0 0 0 1\n");
  expectCleanError(runCli("info --dataset " + q(root)), {(root / "groundtruth.txt").string(), "line 3"});
}

TEST(CliInfo, NanInGroundTruth) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  writeText(root / "groundtruth.txt", "10.0 0 0 0 0 0 0 1\n10.1 nan 0 0 0 0 0 1\n");
  expectCleanError(runCli("info --dataset " + q(root)),
                   {(root / "groundtruth.txt").string(), "line 2", "non-finite"});
}

TEST(CliInfo, MissingImageFile) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  fs::remove(root / "rgb" / "0.png");
  expectCleanError(runCli("info --dataset " + q(root)), {(root / "rgb" / "0.png").string(), "does not exist"});
}

TEST(CliInfo, CheckFindsATruncatedPng) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  truncateFile(root / "rgb" / "1.png");
  // Without --check only the first and last frames are read, so the middle one goes unnoticed.
  EXPECT_EQ(runCli("info --dataset " + q(root)).exit_code, 0);
  expectCleanError(runCli("info --check --dataset " + q(root)), {(root / "rgb" / "1.png").string(), "truncated"});
}

TEST(CliInfo, CheckFindsADepthImageOfTheWrongSize) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  cv::imwrite((root / "depth" / "1.png").string(), cv::Mat(240, 320, CV_16UC1, cv::Scalar(10000)));
  expectCleanError(runCli("info --check --dataset " + q(root)),
                   {(root / "depth" / "1.png").string(), "320x240", "640x480"});
}

TEST(CliInfo, CheckFindsAnImageThatIsNotAnImage) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  // Ends like a PNG (so it passes the truncation check) but is garbage inside.
  writeText(root / "rgb" / "1.png", std::string(64, 'x') + "IEND\xae\x42\x60\x82");
  expectCleanError(runCli("info --check --dataset " + q(root)), {(root / "rgb" / "1.png").string(), "decode"});
}

TEST(CliInfo, BadCameraFiles) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq");
  expectCleanError(runCli("info --dataset " + q(root) + " --calib " + q(dir / "none.yaml")),
                   {(dir / "none.yaml").string(), "does not exist"});
  writeText(dir / "nan.yaml", "width: 640\nheight: 480\nfx: .nan\nfy: 500\ncx: 319.5\ncy: 239.5\n");
  expectCleanError(runCli("info --dataset " + q(root) + " --calib " + q(dir / "nan.yaml")),
                   {(dir / "nan.yaml").string(), "fx"});
  // (Missing fields and broken YAML are in tests/camera; the CLI path is the same.)
  // A camera of another size than the images.
  camera::saveCameraYaml(dir / "small.yaml", camera::PinholeCamera(320, 240, 260, 260, 159.5, 119.5));
  expectCleanError(runCli("info --dataset " + q(root) + " --calib " + q(dir / "small.yaml")),
                   {(root / "rgb" / "0.png").string(), "640x480", "320x240"});
}

TEST(CliInfo, SevenScenesPoseWithNonFiniteValuesMeansNoGroundTruth) {
  // 7-Scenes marks frames where its own tracking failed with -inf poses: such a frame has no ground truth.
  TempDir dir("cnnslam_app");
  cv::imwrite((dir / "frame-000000.color.png").string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(50, 60, 70)));
  writeText(dir / "frame-000000.pose.txt", "-inf 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  const auto r = runCli("info --dataset " + q(dir.path()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("ground truth:"), std::string::npos) << r.output;
  writeText(dir / "frame-000000.pose.txt", "1 0 0 0\n0 1 0 abc\n0 0 1 0\n0 0 0 1\n");
  expectCleanError(runCli("info --dataset " + q(dir.path())), {(dir / "frame-000000.pose.txt").string(), "abc"});
}

TEST(CliInfo, IclNuimMalformedAssociationLine) {
  TempDir dir("cnnslam_app");
  writeText(dir / "living_room.gt.freiburg", "0 0 0 0 0 0 0 1\n");
  writeText(dir / "associations.txt", "0 depth/0.png 0 rgb/0.png\n1 depth/1.png\n");
  expectCleanError(runCli("info --dataset " + q(dir.path())), {(dir / "associations.txt").string(), "line 2"});
}

TEST(CliInfo, NanTimestampInTimesTxt) {
  TempDir dir("cnnslam_app");
  camera::saveCameraYaml(dir / "camera.yaml", camera::PinholeCamera(64, 48, 50, 50, 31.5, 23.5));
  cv::imwrite((dir / "a.png").string(), cv::Mat(48, 64, CV_8UC3, cv::Scalar(50, 60, 70)));
  writeText(dir / "times.txt", "nan\n");
  expectCleanError(runCli("info --dataset " + q(dir.path())), {(dir / "times.txt").string(), "line 1"});
}

TEST(CliInfo, UsageErrorsAreNotCrashes) {
  // CLI11 reports usage errors itself (its own exit codes, not 1); they must still be a clean exit.
  const auto r = runCli("info");
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_LT(r.exit_code, 128) << r.output;
  EXPECT_NE(r.output.find("--dataset"), std::string::npos) << r.output;
}

TEST(CliRun, AFolderWithAnEarlierRunIsRefusedUnlessOverwrite) {
  test::TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir.path());
  const fs::path out = dir / "out";
  const std::string cmd = "run --no-progress --depth-source simulated --max-frames 5 --dataset " + q(root) + " --out " + q(out);
  ASSERT_EQ(runCli(cmd).exit_code, 0);
  writeText(out / "map_semantic.ply", "stale");  // as from an earlier run with --semantic
  writeText(out / "notes.txt", "the user's");
  expectCleanError(runCli(cmd), {out.string(), "not empty", "--overwrite"});
  const auto r = runCli(cmd + " --overwrite");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(fs::exists(out / "map_semantic.ply")) << "an earlier run's output is cleared";
  EXPECT_TRUE(fs::exists(out / "notes.txt")) << "what a run does not write is kept";
  EXPECT_TRUE(fs::exists(out / "run.json"));
}

TEST(CliInfo, ExportsTheGroundTruthAsTum) {
  test::TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir.path());
  const auto r = runCli("info --dataset " + q(root) + " --export-gt " + q(dir / "gt.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(io::readTrajectoryTum(dir / "gt.txt").size(), 3u);
  TumSpec no_gt;
  no_gt.ground_truth = false;
  const fs::path bare = makeTum(dir / "bare", no_gt);
  expectCleanError(runCli("info --dataset " + q(bare) + " --export-gt " + q(dir / "none.txt")),
                   {bare.string(), "no ground truth"});
}

TEST(CliRun, ARunWithoutGroundTruthStillGetsItsTrajectoryPicture) {
  test::TempDir dir("cnnslam_app");
  TumSpec no_gt;
  no_gt.ground_truth = false;
  const fs::path root = makeTum(dir / "seq", no_gt);
  const auto r = runCli("run --no-progress --depth-source sensor --dataset " + q(root) + " --out " + q(dir / "out"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(readText(dir / "out" / "trajectory.svg").find("no ground truth"), std::string::npos);
}

TEST(CliView, AModelThatIsNotARegularFileIsRefusedNotRead) {
  // A FIFO or a device would be read forever: refused before reading (timeout: a hang fails, not blocks).
  test::TempDir dir("cnnslam_app");
  const fs::path fifo = dir / "map.ply";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const fs::path& p : {fifo, fs::path("/dev/zero"), dir.path()}) {
    const auto r = test::runShell("timeout 20 '" + test::cliPath() + "' view --ply " + q(p) + " --out " +
                                  q(dir / "shot.png") + " </dev/null");
    expectCleanError(r, {p.string(), "not a regular file"});
  }
}

TEST(CliSynth, AZeroFocalLengthIsAUsageErrorNotTheDefault) {
  test::TempDir dir("cnnslam_app");
  const auto r = runCli("synth --frames 2 --fx 0 --out " + q(dir / "s"));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_LT(r.exit_code, 128) << r.output;
  EXPECT_NE(r.output.find("--fx"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "s" / "rgb.txt"));
}

TEST(CliInfo, GlobalOptionsGoAnywhereOnTheLine) {
  test::TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir.path());
  const auto after = runCli("info --dataset " + q(root) + " --log-level warn");
  EXPECT_EQ(after.exit_code, 0) << after.output;
  const auto before = runCli("--log-level warn info --dataset " + q(root));
  EXPECT_EQ(before.exit_code, 0) << before.output;
  const auto bad = runCli("info --dataset " + q(root) + " --log-level loud");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("loud"), std::string::npos) << bad.output;
}

// -------------------------------------------------------------------------------------------------- run

constexpr const char* kRun = "run --no-progress --depth-source sensor ";

TEST(CliRun, NonexistentOutputParent) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq", {.frames = 2});
  const fs::path out = dir / "no" / "such" / "out";
  expectCleanError(runCli(std::string(kRun) + "--dataset " + q(root) + " --out " + q(out)),
                   {out.string(), (dir / "no" / "such").string(), "does not exist"});
  EXPECT_FALSE(fs::exists(dir / "no"));
}

TEST(CliRun, OutputPathIsAFile) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq", {.frames = 2});
  writeText(dir / "out", "a file");
  expectCleanError(runCli(std::string(kRun) + "--dataset " + q(root) + " --out " + q(dir / "out")),
                   {(dir / "out").string(), "output folder"});
}

TEST(CliRun, NonexistentDataset) {
  TempDir dir("cnnslam_app");
  expectCleanError(runCli(std::string(kRun) + "--dataset " + q(dir / "nope") + " --out " + q(dir / "out")),
                   {(dir / "nope").string(), "does not exist"});
}

TEST(CliRun, SensorDepthNeedsADatasetWithDepth) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq", {.frames = 2, .depth = false});
  expectCleanError(runCli(std::string(kRun) + "--dataset " + q(root) + " --out " + q(dir / "out")),
                   {root.string(), "depth"});
}

TEST(CliRun, CorruptImageMidSequenceEndsWithAnErrorAndKeepsTheOutputs) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq", {.frames = 5});
  truncateFile(root / "rgb" / "3.png");
  const fs::path out = dir / "out";
  const auto r = runCli(std::string(kRun) + "--dataset " + q(root) + " --out " + q(out));
  expectCleanError(r, {(root / "rgb" / "3.png").string(), "truncated"});

  // The frames before the bad one are kept, and run.json says how the run ended.
  ASSERT_TRUE(fs::exists(out / "trajectory.txt")) << r.output;
  ASSERT_TRUE(fs::exists(out / "keyframes.txt")) << r.output;
  ASSERT_TRUE(fs::exists(out / "run.json")) << r.output;
  EXPECT_EQ(io::readTrajectoryTum(out / "trajectory.txt").size(), 3u);
  const nlohmann::json run = nlohmann::json::parse(readText(out / "run.json"));
  const std::string ended = run.at("ended").get<std::string>();
  EXPECT_EQ(ended.rfind("error: ", 0), 0u) << ended;
  EXPECT_NE(ended.find("3.png"), std::string::npos) << ended;
  EXPECT_EQ(run.at("counts").at("frames").get<int>(), 3);
}

TEST(CliRun, MissingDepthImageMidSequence) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq", {.frames = 4, .ground_truth = false});
  fs::remove(root / "depth" / "2.png");
  const fs::path out = dir / "out";
  expectCleanError(runCli(std::string(kRun) + "--dataset " + q(root) + " --out " + q(out)),
                   {(root / "depth" / "2.png").string(), "does not exist"});
  const nlohmann::json run = nlohmann::json::parse(readText(out / "run.json"));
  EXPECT_EQ(run.at("ended").get<std::string>().rfind("error: ", 0), 0u);
}

TEST(CliRun, AnchorToGroundTruthNeedsGroundTruth) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq", {.frames = 2, .ground_truth = false});
  expectCleanError(runCli(std::string(kRun) + "--anchor-to-gt --dataset " + q(root) + " --out " + q(dir / "out")),
                   {"--anchor-to-gt", "ground truth"});
}

TEST(CliRun, CnnDepthWithAMissingCardNamesIt) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq", {.frames = 2});
  expectCleanError(runCli("run --no-progress --depth-source cnn --model " + q(dir / "nope.yaml") + " --dataset " +
                          q(root) + " --out " + q(dir / "out")),
                   {(dir / "nope.yaml").string()});
  EXPECT_FALSE(fs::exists(dir / "out")) << "nothing is written when the network cannot be loaded";
}

TEST(CliRun, CnnDepthRunsMonocularOnAShortSequence) {
  CNNSLAM_REQUIRE_SHARED(seq, "data/7scenes-redkitchen-a");
  CNNSLAM_REQUIRE_SHARED(weights, "models/pydnet-matterport/pydnet_matterport_640x448.onnx");
  TempDir dir("cnnslam_app");
  const auto r = runCli("run --no-progress --depth-source cnn --max-frames 20 --dataset " + q(seq) + " --out " +
                        q(dir / "out"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto run = nlohmann::json::parse(std::ifstream(dir / "out" / "run.json"));
  EXPECT_EQ(run["depth_source"], "cnn");
  EXPECT_EQ(run["depth_network"]["name"], "pydnet-matterport-320x256") << "the default card";
  EXPECT_EQ(run["counts"]["frames"], 20);
  EXPECT_GE(run["counts"]["keyframes"].get<int>(), 1);
  // Every key-frame's final depth and uncertainty, as 16-bit PNGs at the processing resolution.
  for (const char* name : {"kf_000000_depth.png", "kf_000000_sigma.png", "kf_000000_network.png"}) {
    const cv::Mat png = cv::imread((dir / "out" / "keyframes" / name).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(png.empty()) << name;
    EXPECT_EQ(png.type(), CV_16UC1) << name;
    EXPECT_EQ(png.size(), cv::Size(320, 240)) << name;
    EXPECT_GT(cv::countNonZero(png), 320 * 240 / 2) << name << ": dense";
  }
  EXPECT_TRUE(fs::exists(dir / "out" / "keyframes" / "kf_000000_depth_color.png"));
  const auto ev = nlohmann::json::parse(std::ifstream(dir / "out" / "eval.json"));
  const double share = ev["keyframe_depth"]["final"]["keyframe_median_scale"]["frame_mean"]["correct_share"].get<double>();
  EXPECT_GT(share, 0.10) << "PyDNet's depth at its best scale: about 28% within 10% on this sequence";
}

TEST(CliRun, MonocularIsTheDefaultWhenTheNetworkIsFound) {
  CNNSLAM_REQUIRE_SHARED(seq, "data/7scenes-redkitchen-a");
  CNNSLAM_REQUIRE_SHARED(weights, "models/pydnet-matterport/pydnet_matterport_640x448.onnx");
  TempDir dir("cnnslam_app");
  const auto r = runCli("run --no-progress --max-frames 5 --dataset " + q(seq) + " --out " + q(dir / "out"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("pydnet-matterport"), std::string::npos) << "says which network it used:\n" << r.output;
  const auto run = nlohmann::json::parse(std::ifstream(dir / "out" / "run.json"));
  EXPECT_EQ(run["depth_source"], "cnn");
  EXPECT_EQ(run["depth_network"]["refinement"], true);
}

TEST(CliRun, AutoWithANamedCardThatIsMissingIsAnError) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq", {.frames = 2});
  expectCleanError(runCli("run --no-progress --model " + q(dir / "nope.yaml") + " --dataset " + q(root) + " --out " +
                          q(dir / "out")),
                   {(dir / "nope.yaml").string()});
}

TEST(CliRun, SimulatedNetworkNeedsDepthImages) {
  TempDir dir("cnnslam_app");
  const fs::path root = makeTum(dir / "seq", {.frames = 2, .depth = false});
  expectCleanError(runCli("run --no-progress --depth-source simulated --dataset " + q(root) + " --out " +
                          q(dir / "out")),
                   {"simulated", "depth"});
}

TEST(CliRun, MissingVideoFile) {
  TempDir dir("cnnslam_app");
  expectCleanError(runCli(std::string(kRun) + "--video " + q(dir / "missing.mp4") + " --out " + q(dir / "out")),
                   {(dir / "missing.mp4").string(), "does not exist"});
}

// The input is opened before the depth source is checked, so a missing video is named whatever the mode.
TEST(CliRun, MissingVideoFileIsNamedWhateverTheDepthSource) {
  TempDir dir("cnnslam_app");
  expectCleanError(runCli("run --no-progress --video " + q(dir / "missing.mp4") + " --out " + q(dir / "out")),
                   {(dir / "missing.mp4").string(), "does not exist"});
}

TEST(CliRun, MissingVideoFileWithTheDefaultDepthSourceIsStillACleanError) {
  TempDir dir("cnnslam_app");
  expectCleanError(runCli("run --no-progress --video " + q(dir / "missing.mp4") + " --out " + q(dir / "out")), {});
}

TEST(CliRun, VideoFileThatIsNotAVideo) {
  TempDir dir("cnnslam_app");
  writeText(dir / "bad.mp4", std::string(4096, 'x'));
  expectCleanError(runCli(std::string(kRun) + "--video " + q(dir / "bad.mp4") + " --out " + q(dir / "out")),
                   {(dir / "bad.mp4").string()});
}

TEST(CliRun, VideoHasNoSensorDepth) {
  // A readable video still has no depth images.
  TempDir dir("cnnslam_app");
  const fs::path video = dir / "clip.avi";
  {
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0, cv::Size(64, 48));
    ASSERT_TRUE(writer.isOpened());
    for (int i = 0; i < 3; ++i) writer.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * i, 80, 120)));
  }
  expectCleanError(runCli(std::string(kRun) + "--video " + q(video) + " --out " + q(dir / "out")),
                   {"--depth-source sensor", "depth"});
}

TEST(CliRun, LiveCameraThatIsNotThere) {
  TempDir dir("cnnslam_app");
  // (Where /dev/video57 exists the run gets further and stops at "videos and cameras have no depth".)
  const bool present = fs::exists("/dev/video57");
  expectCleanError(runCli(std::string(kRun) + "--camera 57 --out " + q(dir / "out")),
                   present ? std::vector<std::string>{"depth"} : std::vector<std::string>{"camera 57", "cannot open"});
}

TEST(CliRun, UsageErrorsAreNotCrashes) {
  TempDir dir("cnnslam_app");
  for (const std::string& args :
       {std::string("run --dataset ") + q(dir.path()),  // no --out
        std::string("run --dataset ") + q(dir.path()) + " --video x.mp4 --out " + q(dir / "out")}) {
    const auto r = runCli(args);
    EXPECT_NE(r.exit_code, 0) << args << "\n" << r.output;
    EXPECT_LT(r.exit_code, 128) << args << "\n" << r.output;
  }
}

// ------------------------------------------------------------------------------------------------- demo

TEST(CliDemo, NonexistentOutputParent) {
  TempDir dir("cnnslam_app");
  const fs::path out = dir / "no" / "demo";
  expectCleanError(runCli("demo --out " + q(out)), {out.string(), "does not exist"});
  EXPECT_FALSE(fs::exists(dir / "no"));
}

// ------------------------------------------------------------------------------------------------- eval
// (Missing files, a malformed --est line, non-overlapping timestamps, too few poses and a missing output
// folder are in tests/eval/test_cli_eval.cc.)

class CliEvalBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    data::Trajectory gt;
    for (int k = 0; k < 20; ++k)
      gt.push_back({1.0 + k * 0.1, geometry::SE3(Eigen::Quaterniond::Identity(),
                                                 Eigen::Vector3d(std::cos(0.3 * k), std::sin(0.3 * k), 0.01 * k))});
    io::writeTrajectoryTum(gt_, gt);
  }
  TempDir dir_{"cnnslam_app"};
  fs::path gt_ = dir_ / "gt.txt", bad_ = dir_ / "bad.txt";
};

TEST_F(CliEvalBadInput, MalformedGroundTruthLine) {
  writeText(bad_, "1.0 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 1 extra\n");
  expectCleanError(runCli("eval ate --gt " + q(bad_) + " --est " + q(gt_)), {bad_.string(), "line 2"});
}

TEST_F(CliEvalBadInput, NanInEstimate) {
  writeText(bad_, "1.0 0 0 0 0 0 0 1\n1.1 0 nan 0 0 0 0 1\n");
  expectCleanError(runCli("eval ate --gt " + q(gt_) + " --est " + q(bad_)), {bad_.string(), "line 2", "non-finite"});
}

TEST_F(CliEvalBadInput, UnsortedAndDuplicateTimestamps) {
  writeText(bad_, "1.0 0 0 0 0 0 0 1\n1.2 0 0 0 0 0 0 1\n1.1 0 0 0 0 0 0 1\n");
  expectCleanError(runCli("eval ate --gt " + q(gt_) + " --est " + q(bad_)), {bad_.string(), "line 3", "unsorted"});
  writeText(bad_, "1.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n");
  expectCleanError(runCli("eval ate --gt " + q(gt_) + " --est " + q(bad_)), {bad_.string(), "line 2", "duplicate"});
}

TEST_F(CliEvalBadInput, ZeroQuaternion) {
  writeText(bad_, "1.0 0 0 0 0 0 0 0\n");
  expectCleanError(runCli("eval ate --gt " + q(gt_) + " --est " + q(bad_)), {bad_.string(), "line 1", "quaternion"});
}

TEST_F(CliEvalBadInput, EmptyTrajectory) {
  writeText(bad_, "# nothing here\n");
  expectCleanError(runCli("eval ate --gt " + q(gt_) + " --est " + q(bad_)), {bad_.string(), "no poses"});
  expectCleanError(runCli("eval rpe --gt " + q(bad_) + " --est " + q(gt_)), {bad_.string()});
}

TEST_F(CliEvalBadInput, TruncatedDepthImage) {
  cv::imwrite((dir_ / "d.png").string(), cv::Mat(48, 64, CV_16UC1, cv::Scalar(5000)));
  fs::copy_file(dir_ / "d.png", dir_ / "cut.png");
  truncateFile(dir_ / "cut.png");
  expectCleanError(runCli("eval depth --gt " + q(dir_ / "d.png") + " --est " + q(dir_ / "cut.png")),
                   {(dir_ / "cut.png").string(), "truncated"});
}

TEST_F(CliEvalBadInput, EightBitDepthImage) {
  // (Estimates of another size than the ground truth are resized on purpose: not an error.)
  cv::imwrite((dir_ / "d.png").string(), cv::Mat(48, 64, CV_16UC1, cv::Scalar(5000)));
  cv::imwrite((dir_ / "grey.png").string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(100)));
  expectCleanError(runCli("eval depth --gt " + q(dir_ / "d.png") + " --est " + q(dir_ / "grey.png")),
                   {(dir_ / "grey.png").string(), "16-bit"});
}

}  // namespace
}  // namespace cnnslam

namespace cnnslam {
namespace {
// Ctrl-C ends a run cleanly: exit 0, every output written and valid, run.json saying it was interrupted.
TEST(CliRun, InterruptWritesEverythingGatheredSoFar) {
  CNNSLAM_REQUIRE_SHARED(seq, "data/7scenes-redkitchen-a");
  test::TempDir dir("cnnslam_app");
  const auto r = test::runShell("timeout --preserve-status -s INT 1.5 '" + test::cliPath() + "' run --dataset '" + seq.string() +
                                "' --out '" + (dir / "out").string() + "' </dev/null");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto run = nlohmann::json::parse(std::ifstream(dir / "out" / "run.json"));
  EXPECT_EQ(run["ended"], "interrupted (SIGINT)");
  const int frames = run["counts"]["frames"];
  EXPECT_GT(frames, 0);
  EXPECT_LT(frames, 600);
  EXPECT_EQ(io::readTrajectoryTum(dir / "out" / "trajectory.txt").size(), static_cast<size_t>(frames));
}
}  // namespace
}  // namespace cnnslam
