#include "commands.h"
namespace cnnslam::app {
void registerDemo(CLI::App& root) { (void)root; }
}  // namespace cnnslam::app
