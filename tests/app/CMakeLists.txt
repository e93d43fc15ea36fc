# End-to-end checks of the `cnnslam` program on bad input: each must end with one clear error line and exit 1.
cnnslam_test(test_app SOURCES test_cli_bad_input.cc test_cli_monocular.cc test_cli_config.cc DEPS cnnslam_io cnnslam_camera nlohmann_json::nlohmann_json)
if(TARGET test_app AND TARGET cnnslam_cli)
  add_dependencies(test_app cnnslam_cli)
endif()
# A map saved from one run and loaded by the next, on the 7-Scenes frames (skips without ../shared).
if(TARGET cnnslam_cli AND EXISTS /usr/bin/python3)
  add_test(NAME CliRun.MapSavedAndLoaded
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_map_reuse.py ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}/../shared)
  set_tests_properties(CliRun.MapSavedAndLoaded PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
# Signals at every phase of a run, and what SIGKILL leaves (a rendered sequence: needs no data).
if(TARGET cnnslam_cli AND EXISTS /usr/bin/python3)
  add_test(NAME CliRun.SignalsAtEveryPhase
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_signals.py ${PROJECT_BINARY_DIR})
  set_tests_properties(CliRun.SignalsAtEveryPhase PROPERTIES TIMEOUT 300)
endif()
# Getting the networks' weights: where they were looked for, models fetch into the cache, checksums.
if(TARGET cnnslam_cli AND EXISTS /usr/bin/python3)
  add_test(NAME CliModels.FetchIntoTheCacheAndChecksums
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_models.py ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                   ${PROJECT_SOURCE_DIR}/../shared)
  set_tests_properties(CliModels.FetchIntoTheCacheAndChecksums PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
# The progress bar and log lines on one terminal (a pseudo-terminal; needs no data).
if(TARGET cnnslam_cli AND EXISTS /usr/bin/python3)
  add_test(NAME CliRun.ProgressAndLogLinesDoNotCollide
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_progress.py ${PROJECT_BINARY_DIR})
  set_tests_properties(CliRun.ProgressAndLogLinesDoNotCollide PROPERTIES TIMEOUT 120)
endif()
