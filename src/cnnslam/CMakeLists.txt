# One module a folder; each folder's CMakeLists.txt declares its sources and dependencies.
# Order matters only in that a module's dependencies are declared before it.
add_subdirectory(util)
add_subdirectory(geometry)
add_subdirectory(camera)
add_subdirectory(image)
add_subdirectory(data)
add_subdirectory(io)
add_subdirectory(synth)
add_subdirectory(cnn)
add_subdirectory(eval)
add_subdirectory(depth)
add_subdirectory(tracking)
add_subdirectory(publish)
add_subdirectory(system)

get_property(modules GLOBAL PROPERTY CNNSLAM_MODULES)
add_library(cnnslam INTERFACE)
target_link_libraries(cnnslam INTERFACE ${modules})
