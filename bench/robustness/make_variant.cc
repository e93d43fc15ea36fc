// make_variant: derives a variant of a 7-Scenes folder (frame-NNNNNN.{color.jpg|png,depth.png,pose.txt}),
// renumbered from 0 so that any reader takes it as a sequence of its own, for the robustness benchmark:
//   make_variant SRC OUT [--offset N] [--count N] [--stride N] [--duplicate-first] [--drop SHARE --seed S]
//                        [--reverse] [--gain-from-mid G] [--cover FROM COUNT] [--occlude FROM COUNT]
//                        [--crop X Y W H] [--mirror]
// Frames are symbolic links to the source's files, except those whose intensities change (--gain-from-mid:
// every frame from the middle on multiplied by G, saturating, written as PNG so no second JPEG loss; --cover:
// the variant's frames FROM..FROM+COUNT-1 as a covered lens gives them, dark grey with sensor noise; --occlude:
// over the frames FROM..FROM+COUNT-1 a dark block 40% of the image wide crosses it from left to right, as a
// person walking past the camera: a moving object the scene's depth and the key-frames know nothing of).
// Another camera from the same frames (each frame's colour and depth written as PNG, camera-intrinsics.txt
// written for the new view): --crop, the W x H window at (X, Y), a narrower camera whose principal point is
// off-centre; --mirror, the frames flipped left to right, the scene as its mirror image (a room neither the
// network nor the defaults have seen), with the ground truth mirrored to match (T' = F T F, F = diag(-1, 1, 1, 1)).
// Order of operations: offset and count pick the source frames, then stride, drop, duplicate, reverse; the crop
// comes before the mirror, and both before the changes of intensity.
#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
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

// The numbers of a text file of whitespace-separated values (a 3x3 intrinsics or a 4x4 pose). By strtod, so
// that a pose of inf or nan (7-Scenes' "no ground truth here") passes through as it is.
template <std::size_t N>
std::array<double, N> readNumbers(const fs::path& path) {
  std::ifstream in(path);
  std::array<double, N> v{};
  std::string token;
  for (double& x : v) {
    char* end = nullptr;
    if (!(in >> token) || (x = std::strtod(token.c_str(), &end), end != token.c_str() + token.size()))
      fail(path.string() + ": expected " + std::to_string(N) + " numbers");
  }
  return v;
}

template <std::size_t N>
void writeNumbers(const fs::path& path, const std::array<double, N>& v, int per_row) {
  std::ofstream out(path);
  for (std::size_t i = 0; i < N; ++i) {
    char s[40];
    std::snprintf(s, sizeof s, "%.9e%s", v[i], (i + 1) % per_row == 0 ? "\n" : " ");
    out << s;
  }
  if (!out) fail(path.string() + ": cannot write");
}

// The crop and the mirror of --crop / --mirror (an image as it is when neither is asked).
struct ViewChange {
  cv::Rect crop;  // empty: the whole image
  bool mirror = false;
  bool any() const { return !crop.empty() || mirror; }
  cv::Mat apply(const cv::Mat& img, const fs::path& from) const {
    cv::Mat out = img;
    if (!crop.empty()) {
      if ((crop & cv::Rect(0, 0, img.cols, img.rows)) != crop) fail(from.string() + ": the crop is not inside the image");
      out = out(crop);
    }
    if (mirror) cv::flip(out, out, 1);
    return out.clone();
  }
};
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) fail("usage: make_variant SRC OUT [--offset N] [--count N] [--stride N] [--duplicate-first] "
                     "[--drop SHARE --seed S] [--reverse] [--gain-from-mid G] [--cover FROM COUNT] [--occlude FROM COUNT] "
                     "[--crop X Y W H] [--mirror]");
  const fs::path src = argv[1], out = argv[2];
  int offset = 0, count = -1, stride = 1;
  unsigned seed = 1;
  double drop = 0, gain = 1;
  bool duplicate_first = false, reverse = false;
  int cover_from = -1, cover_count = 0, occlude_from = -1, occlude_count = 0;
  ViewChange view;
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
    } else if (a == "--crop") {
      view.crop.x = std::stoi(value());
      view.crop.y = std::stoi(value());
      view.crop.width = std::stoi(value());
      view.crop.height = std::stoi(value());
      if (view.crop.x < 0 || view.crop.y < 0 || view.crop.width < 1 || view.crop.height < 1) fail("--crop out of range");
    } else if (a == "--mirror") {
      view.mirror = true;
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

  // Into an empty folder only: one left by an earlier variant holds links into the source dataset, which
  // writing a file of the same name would write through.
  if (fs::exists(out) && !fs::is_empty(out, ec)) fail(out.string() + ": not empty (remove it first)");
  fs::create_directories(out, ec);
  if (!fs::is_directory(out)) fail(out.string() + ": cannot create the folder");
  if (!view.any()) {
    for (const char* extra : {"camera-intrinsics.txt", "camera.yaml"})
      if (fs::exists(src / extra)) link(src / extra, out / extra);
  } else {
    if (fs::exists(src / "camera.yaml")) fail(src.string() + ": --crop and --mirror take camera-intrinsics.txt, not camera.yaml");
    const cv::Mat first = cv::imread(colors.front().second.string(), cv::IMREAD_COLOR);
    if (first.empty()) fail(colors.front().second.string() + ": cannot read the image");
    if (!view.crop.empty() && (view.crop & cv::Rect(0, 0, first.cols, first.rows)) != view.crop)
      fail("--crop: the window is not inside the " + std::to_string(first.cols) + "x" + std::to_string(first.rows) +
           " frames");
    // 7-Scenes' nominal camera (640x480) scaled to the frames where the folder has no intrinsics, as the
    // reader takes it.
    const double sx = first.cols / 640.0, sy = first.rows / 480.0;
    std::array<double, 9> K{585 * sx, 0, 320.5 * sx - 0.5, 0, 585 * sy, 240.5 * sy - 0.5, 0, 0, 1};
    if (fs::exists(src / "camera-intrinsics.txt")) K = readNumbers<9>(src / "camera-intrinsics.txt");
    int width = first.cols;
    if (!view.crop.empty()) {
      K[2] -= view.crop.x;
      K[5] -= view.crop.y;
      width = view.crop.width;
    }
    if (view.mirror) K[2] = width - 1 - K[2];  // pixel centres at integers: u' = W - 1 - u
    writeNumbers<9>(out / "camera-intrinsics.txt", K, 3);
  }
  const size_t mid = picked.size() / 2;
  for (size_t n = 0; n < picked.size(); ++n) {
    const auto& [number, color] = colors[static_cast<size_t>(picked[n])];
    const std::string s_src = stem(number), s_out = stem(static_cast<int>(n));
    const bool covered = cover_from >= 0 && static_cast<int>(n) >= cover_from &&
                         static_cast<int>(n) < cover_from + cover_count;
    if (covered) {
      cv::Mat img = cv::imread(color.string(), cv::IMREAD_COLOR);  // for its size
      if (img.empty()) fail(color.string() + ": cannot read the image");
      img = view.apply(img, color);
      cv::Mat noise(img.size(), CV_8UC3);
      cv::theRNG().state = 1234 + n;  // the same variant every time
      cv::randn(noise, cv::Scalar::all(6), cv::Scalar::all(1.0));
      if (!cv::imwrite((out / (s_out + ".color.png")).string(), noise)) fail(out.string() + ": cannot write");
    } else if (occlude_from >= 0 && static_cast<int>(n) >= occlude_from &&
               static_cast<int>(n) < occlude_from + occlude_count) {
      cv::Mat img = cv::imread(color.string(), cv::IMREAD_COLOR);
      if (img.empty()) fail(color.string() + ": cannot read the image");
      img = view.apply(img, color);
      const int w = img.cols * 2 / 5;
      const double k = (static_cast<int>(n) - occlude_from) / static_cast<double>(occlude_count);
      const int x0 = static_cast<int>(-w + k * (img.cols + w));
      const cv::Rect block = cv::Rect(x0, 0, w, img.rows) & cv::Rect(0, 0, img.cols, img.rows);
      if (block.area() > 0) img(block).setTo(cv::Scalar(40, 50, 60));
      if (!cv::imwrite((out / (s_out + ".color.png")).string(), img)) fail(out.string() + ": cannot write");
    } else if (gain != 1 && n >= mid) {
      cv::Mat img = cv::imread(color.string(), cv::IMREAD_COLOR);
      if (img.empty()) fail(color.string() + ": cannot read the image");
      img = view.apply(img, color);
      img.convertTo(img, -1, gain, 0);  // saturates at 255
      if (!cv::imwrite((out / (s_out + ".color.png")).string(), img)) fail(out.string() + ": cannot write");
    } else if (view.any()) {
      const cv::Mat img = cv::imread(color.string(), cv::IMREAD_COLOR);
      if (img.empty()) fail(color.string() + ": cannot read the image");
      if (!cv::imwrite((out / (s_out + ".color.png")).string(), view.apply(img, color))) fail(out.string() + ": cannot write");
    } else {
      link(color, out / (s_out + ".color" + color.extension().string()));
    }
    const fs::path depth = src / (s_src + ".depth.png"), pose = src / (s_src + ".pose.txt");
    if (fs::exists(depth)) {
      if (!view.any()) {
        link(depth, out / (s_out + ".depth.png"));
      } else {
        const cv::Mat d = cv::imread(depth.string(), cv::IMREAD_UNCHANGED);
        if (d.empty()) fail(depth.string() + ": cannot read the image");
        if (!cv::imwrite((out / (s_out + ".depth.png")).string(), view.apply(d, depth))) fail(out.string() + ": cannot write");
      }
    }
    if (fs::exists(pose)) {
      if (!view.mirror) {
        link(pose, out / (s_out + ".pose.txt"));
      } else {
        // The mirror world's camera-to-world: F T F, F = diag(-1, 1, 1, 1) (x negated in both frames).
        std::array<double, 16> T = readNumbers<16>(pose);
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c)
            if ((r == 0) != (c == 0)) T[static_cast<std::size_t>(4 * r + c)] *= -1;
        writeNumbers<16>(out / (s_out + ".pose.txt"), T, 4);
      }
    }
  }
  std::printf("%zu frames\n", picked.size());
  return 0;
}
