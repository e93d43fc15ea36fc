#pragma once
// The browser viewer's server (cpp-httplib on a thread of its own): the page (page.cc), three.js from where
// Debian's libjs-three installs it (nothing vendored), and the viewer's state:
//   GET /                 the page
//   GET /api/state        JSON (ViewerState::state())
//   GET /api/points       float32 x y z r g b per point
//   GET /api/frame.jpg    the current frame
// It binds to 127.0.0.1 unless told otherwise.
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "cnnslam/viewer/viewer_state.h"

namespace httplib {
class Server;
}

namespace cnnslam::viewer {

class WebServer {
 public:
  // Port 0: a free one (port() says which). Throws cnnslam::Error when three.js is not in `three_dir` or the
  // address and port cannot be bound.
  WebServer(const ViewerState& state, const std::string& address, int port,
            const std::filesystem::path& three_dir = "/usr/share/javascript/three");
  ~WebServer();  // stops serving
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;
  int port() const { return port_; }
  std::string url() const;

 private:
  std::unique_ptr<httplib::Server> server_;
  std::string address_;
  int port_ = 0;
  std::thread thread_;
};

// The viewer's page (HTML with its script; it loads /three.min.js and /OrbitControls.js).
const char* viewerPage();

}  // namespace cnnslam::viewer
