cnnslam_test(test_io SOURCES test_trajectory_tum.cc test_image_io.cc test_datasets.cc test_rendered_formats.cc
  DEPS cnnslam_io cnnslam_synth)
