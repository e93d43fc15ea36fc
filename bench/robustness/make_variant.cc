// make_variant: derives a variant of a 7-Scenes folder (frame-NNNNNN.{color.jpg|png,depth.png,pose.txt}),
// renumbered from 0 so that any reader takes it as a sequence of its own, for the robustness benchmark:
//   make_variant SRC OUT [--offset N] [--count N] [--stride N] [--duplicate-first] [--drop SHARE --seed S]
//                        [--reverse] [--gain-from-mid G] [--cover FROM COUNT] [--occlude FROM COUNT]
// Frames are symbolic links to the source's files, except those whose intensities change (--gain-from-mid:
// every frame from the middle on multiplied by G, saturating, written as PNG so no second JPEG loss; --cover:
// the variant's frames FROM..FROM+COUNT-1 as a covered lens gives them, dark grey with sensor noise; --occlude:
// over the frames FROM..FROM+COUNT-1 a dark block 40% of the image wide crosses it from left to right, as a
// person walking past the camera: a moving object the scene's depth and the key-frames know nothing of).
// Order of operations: offset and count pick the source frames, then stride, drop, duplicate, reverse.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <regex>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace fs = std::filesystem;

namespace {
[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "make_variant: %s\n", what.c_str());
  std::exit(2);
}

std::string stem(int n) {
  char s[32];
  std::snprintf(s, sizeof(s), "frame-%06d", n);
  return s;
}

void link(const fs::path& target, const fs::path& at) {
  std::error_code ec;
  fs::create_symlink(fs::absolute(target), at, ec);
  if (ec) fail(at.string() + ": cannot create link: " + ec.message());
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) fail("usage: make_variant SRC OUT [--offset N] [--count N] [--stride N] [--duplicate-first] "
                     "[--drop SHARE --seed S] [--reverse] [--gain-from-mid G]");
  const fs::path src = argv[1], out = argv[2];
  int offset = 0, count = -1, stride = 1;
  unsigned seed = 1;
  double drop = 0, gain = 1;
  bool duplicate_first = false, reverse = false;
  int cover_from = -1, cover_count = 0, occlude_from = -1, occlude_count = 0;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) fail(a + " needs a value");
      return argv[++i];
    };
    if (a == "--offset") offset = std::stoi(value());
    else if (a == "--count") count = std::stoi(value());
    else if (a == "--stride") stride = std::stoi(value());
    else if (a == "--drop") drop = std::stod(value());
    else if (a == "--seed") seed = static_cast<unsigned>(std::stoul(value()));
    else if (a == "--gain-from-mid") gain = std::stod(value());
    else if (a == "--duplicate-first") duplicate_first = true;
    else if (a == "--reverse") reverse = true;
    else if (a == "--cover") {
      cover_from = std::stoi(value());
      cover_count = std::stoi(value());
    } else if (a == "--occlude") {
      occlude_from = std::stoi(value());
      occlude_count = std::stoi(value());
    }
    else fail("unknown option " + a);
  }
  if (stride < 1 || offset < 0 || !(drop >= 0 && drop < 1) || !(gain > 0) || cover_count < 0 || occlude_count < 0)
    fail("option out of range");

  const std::regex color_re(R"(frame-(\d{6})\.color\.(png|jpg))");
  std::vector<std::pair<int, fs::path>> colors;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(src, ec)) {
    std::smatch m;
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, m, color_re)) colors.emplace_back(std::stoi(m[1]), e.path());
  }
  if (ec) fail(src.string() + ": " + ec.message());
  std::sort(colors.begin(), colors.end());
  if (offset >= static_cast<int>(colors.size())) fail(src.string() + ": offset beyond its frames");

  std::vector<int> picked;  // source frame numbers, in the variant's order
  const int end = count < 0 ? static_cast<int>(colors.size()) : std::min<int>(colors.size(), offset + count);
  for (int i = offset; i < end; i += stride) picked.push_back(i);
  if (drop > 0) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<int> kept;
    for (size_t i = 0; i < picked.size(); ++i)
      if (i == 0 || u(rng) >= drop) kept.push_back(picked[i]);  // the first stays: the run starts where asked
    picked = kept;
  }
  if (duplicate_first && !picked.empty()) picked.insert(picked.begin(), picked.front());
  if (reverse) std::reverse(picked.begin(), picked.end());

  fs::create_directories(out, ec);
  if (!fs::is_directory(out)) fail(out.string() + ": cannot create the folder");
  for (const char* extra : {"camera-intrinsics.txt", "camera.yaml"})
    if (fs::exists(src / extra)) link(src / extra, out / extra);
  const size_t mid = picked.size() / 2;
  for (size_t n = 0; n < picked.size(); ++n) {
    const auto& [number, color] = colors[static_cast<size_t>(picked[n])];
    const std::string s_src = stem(number), s_out = stem(static_cast<int>(n));
    const bool covered = cover_from >= 0 && static_cast<int>(n) >= cover_from &&
                         static_cast<int>(n) < cover_from + cover_count;
    if (covered) {
      cv::Mat img = cv::imread(color.string(), cv::IMREAD_COLOR);  // for its size
      if (img.empty()) fail(color.string() + ": cannot read the image");
      cv::Mat noise(img.size(), CV_8UC3);
      cv::theRNG().state = 1234 + n;  // the same variant every time
      cv::randn(noise, cv::Scalar::all(6), cv::Scalar::all(1.0));
      if (!cv::imwrite((out / (s_out + ".color.png")).string(), noise)) fail(out.string() + ": cannot write");
    } else if (occlude_from >= 0 && static_cast<int>(n) >= occlude_from &&
               static_cast<int>(n) < occlude_from + occlude_count) {
      cv::Mat img = cv::imread(color.string(), cv::IMREAD_COLOR);
      if (img.empty()) fail(color.string() + ": cannot read the image");
      const int w = img.cols * 2 / 5;
      const double k = (static_cast<int>(n) - occlude_from) / static_cast<double>(occlude_count);
      const int x0 = static_cast<int>(-w + k * (img.cols + w));
      const cv::Rect block = cv::Rect(x0, 0, w, img.rows) & cv::Rect(0, 0, img.cols, img.rows);
      if (block.area() > 0) img(block).setTo(cv::Scalar(40, 50, 60));
      if (!cv::imwrite((out / (s_out + ".color.png")).string(), img)) fail(out.string() + ": cannot write");
    } else if (gain != 1 && n >= mid) {
      cv::Mat img = cv::imread(color.string(), cv::IMREAD_COLOR);
      if (img.empty()) fail(color.string() + ": cannot read the image");
      img.convertTo(img, -1, gain, 0);  // saturates at 255
      if (!cv::imwrite((out / (s_out + ".color.png")).string(), img)) fail(out.string() + ": cannot write");
    } else {
      link(color, out / (s_out + ".color" + color.extension().string()));
    }
    for (const char* suffix : {".depth.png", ".pose.txt"})
      if (fs::exists(src / (s_src + suffix))) link(src / (s_src + suffix), out / (s_out + suffix));
  }
  std::printf("%zu frames\n", picked.size());
  return 0;
}
