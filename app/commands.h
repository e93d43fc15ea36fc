#pragma once
// Each subcommand of the `cnnslam` program lives in its own file and registers itself here.
// A subcommand's callback does its work and returns normally on success; on bad input it throws
// cnnslam::Error, which main() prints as one line "cnnslam: error: <message>" and exits with 1.
#include <CLI/CLI.hpp>

namespace cnnslam::app {

void registerSynth(CLI::App& root);    // cmd_synth.cc: render a synthetic sequence
void registerEval(CLI::App& root);     // cmd_eval.cc: ATE / RPE / depth accuracy
void registerInfo(CLI::App& root);     // cmd_info.cc: describe a dataset
void registerDemo(CLI::App& root);     // cmd_demo.cc: synth + the pipeline on it
void registerRun(CLI::App& root);      // cmd_run.cc: the pipeline on a dataset, video or camera
void registerPredict(CLI::App& root);  // cmd_predict.cc: the depth / segmentation networks on images
void registerView(CLI::App& root);     // cmd_view.cc: a headless picture of a model file
void registerConfig(CLI::App& root);   // cmd_config.cc: the configuration as YAML
void registerModels(CLI::App& root);   // cmd_models.cc: the networks' cards and weights

}  // namespace cnnslam::app
