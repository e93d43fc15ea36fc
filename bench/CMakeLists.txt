# Benchmarks print tables; they are never run as tests.
foreach(dir geometry image synth eval tracking cnn depth robustness)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
