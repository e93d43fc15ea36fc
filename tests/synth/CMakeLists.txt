cnnslam_test(test_synth SOURCES test_synth.cc DEPS cnnslam_synth)
if(TARGET test_synth AND TARGET cnnslam_cli)
  add_dependencies(test_synth cnnslam_cli)  # SynthCli runs the program
endif()
