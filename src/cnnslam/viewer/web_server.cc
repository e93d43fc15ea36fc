#include "cnnslam/viewer/web_server.h"

#include <httplib.h>
#include <spdlog/spdlog.h>


#include "cnnslam/util/atomic_file.h"
#include "cnnslam/util/error.h"

namespace cnnslam::viewer {
namespace fs = std::filesystem;

namespace {
std::string readFile(const fs::path& p) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec))
    throw Error(p, "not found (the viewer serves three.js from Debian's libjs-three: apt install libjs-three)");
  return util::readTextFile(p, "three.js file");
}
}  // namespace

WebServer::WebServer(const ViewerState& state, const std::string& address, int port, const fs::path& three_dir)
    : server_(std::make_unique<httplib::Server>()), address_(address) {
  // Read once: a missing package is an error now, not a broken page later.
  auto three = std::make_shared<std::string>(readFile(three_dir / "build" / "three.min.js"));
  auto controls = std::make_shared<std::string>(readFile(three_dir / "examples" / "js" / "controls" / "OrbitControls.js"));
  httplib::Server& s = *server_;
  s.Get("/", [](const httplib::Request&, httplib::Response& res) { res.set_content(viewerPage(), "text/html"); });
  s.Get("/three.min.js", [three](const httplib::Request&, httplib::Response& res) {
    res.set_content(*three, "application/javascript");
  });
  s.Get("/OrbitControls.js", [controls](const httplib::Request&, httplib::Response& res) {
    res.set_content(*controls, "application/javascript");
  });
  s.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) { res.status = 204; });
  s.Get("/api/state", [&state](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(state.state().dump(), "application/json");
  });
  s.Get("/api/points", [&state](const httplib::Request& req, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    // ?colour=class: the model's points by class where it has classes.
    res.set_content(state.pointsBinary(req.get_param_value("colour") == "class"), "application/octet-stream");
  });
  s.Get("/api/frame.jpg", [&state](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    const std::string jpeg = state.frameJpeg();
    if (jpeg.empty()) res.status = 204;
    else res.set_content(jpeg, "image/jpeg");
  });
  if (port == 0) {
    port_ = s.bind_to_any_port(address);
    if (port_ <= 0) throw Error("viewer: cannot bind to " + address);
  } else {
    if (port < 1 || port > 65535) throw Error("viewer: port must be between 1 and 65535, got " + std::to_string(port));
    if (!s.bind_to_port(address, port))
      throw Error("viewer: cannot bind to " + address + ":" + std::to_string(port) + " (in use, or not an address here)");
    port_ = port;
  }
  thread_ = std::thread([this] { server_->listen_after_bind(); });
  spdlog::info("viewer: {}", url());
}

WebServer::~WebServer() {
  server_->stop();
  if (thread_.joinable()) thread_.join();
}

std::string WebServer::url() const {
  const std::string host = address_.find(':') != std::string::npos ? "[" + address_ + "]" : address_;
  return "http://" + (address_ == "0.0.0.0" ? std::string("127.0.0.1") : host) + ":" + std::to_string(port_) + "/";
}

}  // namespace cnnslam::viewer
