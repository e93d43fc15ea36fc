cnnslam_module(geometry)
