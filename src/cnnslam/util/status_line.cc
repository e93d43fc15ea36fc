#include "cnnslam/util/status_line.h"

#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <memory>

namespace cnnslam::util {
namespace {

// Forwards to the terminal sink, each message with the status line out of the way.
class StatusAwareSink : public spdlog::sinks::sink {
 public:
  explicit StatusAwareSink(std::shared_ptr<spdlog::sinks::sink> inner) : inner_(std::move(inner)) {}
  void log(const spdlog::details::log_msg& msg) override {
    StatusLine::instance().around([&] {
      inner_->log(msg);
      inner_->flush();  // before the bar is drawn again on the other stream
    });
  }
  void flush() override { inner_->flush(); }
  void set_pattern(const std::string& pattern) override { inner_->set_pattern(pattern); }
  void set_formatter(std::unique_ptr<spdlog::formatter> formatter) override {
    inner_->set_formatter(std::move(formatter));
  }

 private:
  std::shared_ptr<spdlog::sinks::sink> inner_;
};

}  // namespace

StatusLine& StatusLine::instance() {
  static StatusLine line;
  return line;
}

void StatusLine::erase() const {
  std::fputs("\r\033[K", stderr);
  std::fflush(stderr);
}

void StatusLine::draw() const {
  std::fprintf(stderr, "\r%s\033[K", text_.c_str());
  std::fflush(stderr);
}

void StatusLine::show(const std::string& text) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::fflush(stdout);  // what was printed before the bar stays before it
  text_ = text;
  shown_ = true;
  draw();
}

void StatusLine::end() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!shown_) return;
  std::fputs("\n", stderr);
  std::fflush(stderr);
  shown_ = false;
  text_.clear();
}

void installStatusAwareLogger() {
  auto sink = std::make_shared<StatusAwareSink>(std::make_shared<spdlog::sinks::stdout_color_sink_mt>());
  auto logger = std::make_shared<spdlog::logger>("", sink);
  logger->set_level(spdlog::default_logger()->level());
  spdlog::set_default_logger(logger);
}

void Progress::update(size_t done, int keyframes, int lost) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_ < std::chrono::milliseconds(100) && done != total_) return;
  last_ = now;
  const double s = std::chrono::duration<double>(now - start_).count();
  const double fps = s > 0 ? static_cast<double>(done) / s : 0.0;
  char text[160];
  if (total_ > 0) {
    const int width = 30;
    const int filled = static_cast<int>(static_cast<size_t>(width) * std::min(done, total_) / total_);
    std::snprintf(text, sizeof text, "[%.*s%*s] %zu/%zu  %.1f fps  kf %d  lost %d", filled,
                  "##############################", width - filled, "", done, total_, fps, keyframes, lost);
  } else {
    std::snprintf(text, sizeof text, "%zu frames  %.1f fps  kf %d  lost %d", done, fps, keyframes, lost);
  }
  StatusLine::instance().show(text);
  shown_ = true;
}

void Progress::finish() {
  if (!shown_) return;
  StatusLine::instance().end();
  shown_ = false;
}

}  // namespace cnnslam::util
