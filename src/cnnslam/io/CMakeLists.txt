cnnslam_module(io
  SOURCES trajectory_tum.cc image_io.cc frame_source.cc list_dataset.cc open_dataset.cc
          tum_rgbd_dataset.cc icl_nuim_dataset.cc seven_scenes_dataset.cc image_folder_dataset.cc video_source.cc open_input.cc
          live_trajectory.cc
  DEPS cnnslam_data cnnslam_camera cnnslam_publish cnnslam_util ${OpenCV_LIBS} JPEG::JPEG spdlog::spdlog)
