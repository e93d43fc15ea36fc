cnnslam_test(test_system SOURCES test_odometry.cc test_monocular.cc test_keyframe_graph.cc test_keyframe_maps.cc test_keyframe_store.cc test_system_config.cc test_system_facade.cc test_map_file.cc test_model_builder.cc ../support/orbit_views.cc
  DEPS cnnslam_system cnnslam_synth cnnslam_eval)
