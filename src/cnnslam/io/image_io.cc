#include "cnnslam/io/image_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <string>
#include <vector>

#include <csetjmp>
#include <cstdio>

#include <jerror.h>
#include <jpeglib.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::io {
namespace fs = std::filesystem;

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// libjpeg's errors end the decode (longjmp back); its warnings are recorded: a stream whose image data ends
// before the last block (a truncated file, even with an end-of-image marker written after the cut) is only
// a warning to it, and OpenCV decodes such a file to a grey-padded image without a word.
struct JpegErrors {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  bool data_ends_early = false;
};

void jpegErrorExit(j_common_ptr info) { std::longjmp(reinterpret_cast<JpegErrors*>(info->err)->jump, 1); }

void jpegMessage(j_common_ptr info, int level) {
  if (level >= 0) return;  // trace messages
  const int code = info->err->msg_code;
  if (code == JWRN_JPEG_EOF || code == JWRN_HIT_MARKER) reinterpret_cast<JpegErrors*>(info->err)->data_ends_early = true;
}

// The decoders allocate the whole image before reading its data, so a header that claims more pixels than
// any camera gives (a corrupt or hostile file) is refused before decoding: 100 megapixels, over 10 times 4K.
constexpr std::uint64_t kMaxImagePixels = 100'000'000;

void checkImageSize(const fs::path& path, std::uint64_t width, std::uint64_t height) {
  if (width * height > kMaxImagePixels)
    throw Error(path, "image header says " + std::to_string(width) + "x" + std::to_string(height) +
                          " pixels, over the 100-megapixel limit (corrupt?)");
}

// A TIFF's first image size from its first directory (classic TIFF, either byte order): tags ImageWidth (256)
// and ImageLength (257), SHORT or LONG. False where the header is not one (the decoder then says why).
bool tiffImageSize(std::ifstream& in, std::streamoff size, std::uint64_t& width, std::uint64_t& height) {
  unsigned char head[8];
  in.seekg(0);
  if (size < 8 || !in.read(reinterpret_cast<char*>(head), 8)) return false;
  const bool little = head[0] == 'I' && head[1] == 'I';
  if (!little && !(head[0] == 'M' && head[1] == 'M')) return false;
  const auto u16 = [little](const unsigned char* b) {
    return little ? std::uint32_t{b[0]} | (std::uint32_t{b[1]} << 8) : (std::uint32_t{b[0]} << 8) | std::uint32_t{b[1]};
  };
  const auto u32 = [little](const unsigned char* b) {
    return little ? std::uint32_t{b[0]} | (std::uint32_t{b[1]} << 8) | (std::uint32_t{b[2]} << 16) | (std::uint32_t{b[3]} << 24)
                  : (std::uint32_t{b[0]} << 24) | (std::uint32_t{b[1]} << 16) | (std::uint32_t{b[2]} << 8) | std::uint32_t{b[3]};
  };
  if (u16(head + 2) != 42) return false;  // BigTIFF (43) is left to the decoder's own limit
  const std::uint32_t ifd = u32(head + 4);
  unsigned char count_bytes[2];
  if (ifd + 2u > static_cast<std::uint64_t>(size)) return false;
  in.seekg(ifd);
  if (!in.read(reinterpret_cast<char*>(count_bytes), 2)) return false;
  const std::uint32_t entries = std::min<std::uint32_t>(u16(count_bytes), 4096);
  bool have_width = false, have_height = false;
  for (std::uint32_t i = 0; i < entries; ++i) {
    unsigned char e[12];
    if (!in.read(reinterpret_cast<char*>(e), 12)) break;
    const std::uint32_t tag = u16(e), type = u16(e + 2);
    if (tag != 256 && tag != 257) continue;
    const std::uint64_t value = type == 3 ? u16(e + 8) : type == 4 ? u32(e + 8) : 0;
    (tag == 256 ? width : height) = value;
    (tag == 256 ? have_width : have_height) = true;
  }
  return have_width && have_height;
}

// Every other format, and what a header check here cannot read: OpenCV's own limit (its decoders refuse
// larger images before allocating), set to the same 100 megapixels unless the user set it.
void limitDecoders() {
  static std::once_flag once;
  std::call_once(once, [] { ::setenv("OPENCV_IO_MAX_IMAGE_PIXELS", "100000000", 0); });
}

// Decodes the whole entropy-coded stream (at 1/8 scale, grey: every block is still read) and says whether
// it ends early. `bytes` is the file's content; a size over the limit is thrown as an Error for `path`.
bool jpegEndsEarly(const std::vector<unsigned char>& bytes, const fs::path& path) {
  jpeg_decompress_struct cinfo{};
  JpegErrors errors;
  cinfo.err = jpeg_std_error(&errors.mgr);
  errors.mgr.error_exit = jpegErrorExit;
  errors.mgr.emit_message = jpegMessage;
  // Nothing with a destructor lives between setjmp and the longjmp: only C structs and a plain buffer.
  static thread_local std::vector<unsigned char> row;
  if (setjmp(errors.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return true;  // a fatal error: not a whole image either
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&cinfo, TRUE);
  if (std::uint64_t{cinfo.image_width} * cinfo.image_height > kMaxImagePixels) {
    const std::uint64_t w = cinfo.image_width, h = cinfo.image_height;
    jpeg_destroy_decompress(&cinfo);
    checkImageSize(path, w, h);  // throws (after the decoder's memory is freed, not across libjpeg's frames)
  }
  cinfo.scale_num = 1;
  cinfo.scale_denom = 8;
  cinfo.out_color_space = JCS_GRAYSCALE;
  cinfo.dct_method = JDCT_IFAST;
  cinfo.do_fancy_upsampling = FALSE;
  jpeg_start_decompress(&cinfo);
  row.resize(static_cast<std::size_t>(cinfo.output_width) * static_cast<std::size_t>(cinfo.output_components));
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW rows[1] = {row.data()};
    jpeg_read_scanlines(&cinfo, rows, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return errors.data_ends_early;
}

// Reads the last bytes to catch a truncated file that a decoder would silently pad.
void checkNotTruncated(const fs::path& path) {
  limitDecoders();
  const std::string ext = lower(path.extension().string());
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error(path, "cannot open image");
  const std::streamoff size = in.tellg();
  if (size == 0) throw Error(path, "image file is empty");
  if (ext == ".png") {
    // Every complete PNG ends with the IEND chunk: "IEND" + 4-byte CRC.
    if (size < 12) throw Error(path, "truncated PNG (no IEND chunk)");
    char tail[8];
    in.seekg(size - 8);
    in.read(tail, 8);
    if (std::string(tail, 4) != "IEND") throw Error(path, "truncated PNG (no IEND chunk)");
    // Signature (8 bytes), then the IHDR chunk: length, "IHDR", width and height (big-endian).
    unsigned char head[24];
    in.seekg(0);
    if (size >= 24 && in.read(reinterpret_cast<char*>(head), 24) && std::string(reinterpret_cast<char*>(head) + 12, 4) == "IHDR") {
      const auto be32 = [&](int i) {
        return (std::uint64_t{head[i]} << 24) | (std::uint64_t{head[i + 1]} << 16) | (std::uint64_t{head[i + 2]} << 8) |
               std::uint64_t{head[i + 3]};
      };
      checkImageSize(path, be32(16), be32(20));
    }
  } else if (ext == ".jpg" || ext == ".jpeg") {
    // A JPEG ends with the EOI marker FF D9 (some writers pad a few bytes after it).
    const std::streamoff n = std::min<std::streamoff>(size, 64);
    std::vector<unsigned char> tail(static_cast<size_t>(n));
    in.seekg(size - n);
    in.read(reinterpret_cast<char*>(tail.data()), n);
    bool found = false;
    for (std::streamoff i = n - 2; i >= 0 && !found; --i) found = tail[i] == 0xFF && tail[i + 1] == 0xD9;
    if (!found) throw Error(path, "truncated JPEG (no end-of-image marker)");
    std::vector<unsigned char> bytes(static_cast<std::size_t>(size));
    in.seekg(0);
    in.read(reinterpret_cast<char*>(bytes.data()), size);
    if (!in || jpegEndsEarly(bytes, path)) throw Error(path, "truncated or corrupt JPEG (its image data ends early)");
  } else if (ext == ".tif" || ext == ".tiff") {
    std::uint64_t width = 0, height = 0;
    if (tiffImageSize(in, size, width, height)) checkImageSize(path, width, height);
  }
}
}  // namespace

cv::Mat readColorImage(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(path, "image file does not exist");
  checkNotTruncated(path);
  cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (image.empty()) throw Error(path, "cannot decode image (corrupt or not an image)");
  if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 257.0);
  if (image.depth() != CV_8U) throw Error(path, "unsupported colour image type (expected 8 or 16 bit)");
  if (image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
  else if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  else if (image.channels() != 3)
    throw Error(path, "unsupported colour image with " + std::to_string(image.channels()) + " channels");
  return image;
}

cv::Mat readDepthImage(const fs::path& path, double depth_factor, cv::Size expected) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(path, "depth file does not exist");
  checkNotTruncated(path);
  cv::Mat raw = cv::imread(path.string(), cv::IMREAD_ANYDEPTH | cv::IMREAD_GRAYSCALE);
  if (raw.empty()) throw Error(path, "cannot decode depth image (corrupt or not an image)");
  if (!expected.empty() && raw.size() != expected)
    throw Error(path, "depth image is " + std::to_string(raw.cols) + "x" + std::to_string(raw.rows) +
                          ", expected " + std::to_string(expected.width) + "x" + std::to_string(expected.height));
  cv::Mat depth_m;
  if (raw.depth() == CV_16U) {
    // 65535 is the "no reading" marker of 7-Scenes (and never a real depth in TUM's 1/5000 m units).
    cv::Mat invalid = raw == 65535;
    raw.convertTo(depth_m, CV_32F, 1.0 / depth_factor);
    depth_m.setTo(0.0f, invalid);
  } else if (raw.depth() == CV_32F) {
    depth_m = raw;
    // Non-finite and negative values mean "no depth" downstream.
    cv::patchNaNs(depth_m, 0.0);
    cv::max(depth_m, 0.0, depth_m);
    cv::Mat inf_mask = depth_m == std::numeric_limits<float>::infinity();
    depth_m.setTo(0.0f, inf_mask);
  } else {
    throw Error(path, "depth image must be 16-bit (scaled) or 32-bit float (metres)");
  }
  return depth_m;
}

void writeDepthPng(const fs::path& path, const cv::Mat& depth_m, double depth_factor) {
  CV_Assert(depth_m.type() == CV_32FC1);
  cv::Mat scaled(depth_m.size(), CV_16UC1);
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* d = depth_m.ptr<float>(y);
    uint16_t* o = scaled.ptr<uint16_t>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      const double v = d[x] * depth_factor;
      o[x] = (std::isfinite(v) && v > 0) ? static_cast<uint16_t>(std::min(65535.0, std::round(v))) : 0;
    }
  }
  util::writeImageAtomic(path, scaled);
}

}  // namespace cnnslam::io
