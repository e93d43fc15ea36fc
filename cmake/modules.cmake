# cnnslam_module(NAME SOURCES ... DEPS ...): a static library cnnslam_<NAME> for src/cnnslam/<NAME>
# (an interface library when the module is header-only). The umbrella target `cnnslam` links them all;
# tests link only the modules they exercise, so one module builds on its own.
# With CNNSLAM_STRICT=OFF (for a tree that others are editing) a module or test whose sources are not all
# there yet is skipped with a warning instead of failing the configure; CI keeps the default ON.
include(GNUInstallDirs)
option(CNNSLAM_STRICT "Fail the configure on missing sources" ON)
function(cnnslam_sources_present out)
  set(ok TRUE)
  foreach(src ${ARGN})
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
      set(ok FALSE)
    endif()
  endforeach()
  set(${out} ${ok} PARENT_SCOPE)
endfunction()

function(cnnslam_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS" ${ARGN})
  cnnslam_sources_present(present ${M_SOURCES})
  if(NOT CNNSLAM_STRICT AND NOT present)
    message(WARNING "module ${name}: sources missing, skipped")
    return()
  endif()
  set(target cnnslam_${name})
  if(M_SOURCES)
    add_library(${target} STATIC ${M_SOURCES})
    target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${target} PUBLIC Eigen3::Eigen ${M_DEPS})
  else()
    add_library(${target} INTERFACE)
    target_include_directories(${target} INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
                                                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_link_libraries(${target} INTERFACE Eigen3::Eigen ${M_DEPS})
  endif()
  set_property(GLOBAL APPEND PROPERTY CNNSLAM_MODULES ${target})
endfunction()

# cnnslam_test(NAME SOURCES ... DEPS ...): one gtest executable registered with ctest.
# Tests find ../shared through CNNSLAM_SHARED_DIR and the CLI through CNNSLAM_BIN (default: the build's
# app/cnnslam, compiled into test_support; only tests that run the CLI add_dependencies on cnnslam_cli).
function(cnnslam_test name)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
  cnnslam_sources_present(present ${T_SOURCES})
  set(deps_present TRUE)
  foreach(dep ${T_DEPS})
    if(dep MATCHES "^cnnslam_" AND NOT TARGET ${dep})
      set(deps_present FALSE)
    endif()
  endforeach()
  if(NOT CNNSLAM_STRICT AND (NOT present OR NOT T_SOURCES OR NOT deps_present))
    message(WARNING "test ${name}: sources or modules missing, skipped")
    return()
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_DEPS} cnnslam_test_support GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "CNNSLAM_SHARED_DIR=${PROJECT_SOURCE_DIR}/../shared")
endfunction()
