# The readers' fuzz targets: one LLVMFuzzerTestOneInput each, built two ways.
# - In the normal build (and its ASan+UBSan build) as fuzz_<reader>_replay, run by ctest over the seed corpus
#   in corpus/<reader>/: every input a fuzz run once broke on stays a test.
# - With -DCNNSLAM_FUZZ=ON (clang; scripts/fuzz.sh) as libFuzzer programs fuzz_<reader>.
set(CNNSLAM_FUZZ_READERS image depth tum_list trajectory camera_yaml model_card ply)
set(fuzz_deps_image cnnslam_io)
set(fuzz_deps_depth cnnslam_io)
set(fuzz_deps_tum_list cnnslam_io)
set(fuzz_deps_trajectory cnnslam_io)
set(fuzz_deps_camera_yaml cnnslam_camera)
set(fuzz_deps_model_card cnnslam_cnn)
set(fuzz_deps_ply cnnslam_map)

if(CNNSLAM_FUZZ)
  add_custom_target(fuzz_targets)
  foreach(reader ${CNNSLAM_FUZZ_READERS})
    add_executable(fuzz_${reader} fuzz_${reader}.cc)
    target_link_libraries(fuzz_${reader} PRIVATE ${fuzz_deps_${reader}})
    target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzz_targets fuzz_${reader})
  endforeach()
else()
  foreach(reader ${CNNSLAM_FUZZ_READERS})
    add_executable(fuzz_${reader}_replay fuzz_${reader}.cc replay_main.cc)
    target_link_libraries(fuzz_${reader}_replay PRIVATE ${fuzz_deps_${reader}})
    add_test(NAME Fuzz.${reader}.SeedCorpusReplays
             COMMAND fuzz_${reader}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${reader})
  endforeach()
endif()
