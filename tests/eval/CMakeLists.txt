cnnslam_test(test_eval
  SOURCES test_ate.cc test_rpe.cc test_depth_metrics.cc test_plot_svg.cc test_ate_reference.cc
          test_surface_metrics.cc
  DEPS cnnslam_eval)
if(TARGET test_eval)
  # The numpy reference for ATE (run through /usr/bin/python3; the test skips without numpy).
  target_compile_definitions(test_eval PRIVATE CNNSLAM_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/tests/fixtures")
endif()

# The `cnnslam eval` subcommands, through the built program.
cnnslam_test(test_eval_cli SOURCES test_cli_eval.cc DEPS cnnslam_eval cnnslam_io cnnslam_map)
if(TARGET test_eval_cli AND TARGET cnnslam_cli)
  add_dependencies(test_eval_cli cnnslam_cli)
endif()
