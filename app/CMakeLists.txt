add_executable(cnnslam_cli main.cc cmd_synth.cc cmd_eval.cc cmd_info.cc cmd_demo.cc cmd_run.cc cmd_predict.cc cmd_view.cc run_pipeline.cc keyframe_outputs.cc model_outputs.cc)
set_target_properties(cnnslam_cli PROPERTIES OUTPUT_NAME cnnslam)
target_include_directories(cnnslam_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cnnslam_cli PRIVATE cnnslam CLI11::CLI11 spdlog::spdlog)
