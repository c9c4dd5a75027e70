# One library; every domain folder's sources are picked up, so a new file needs no edit here.
file(GLOB_RECURSE MOTION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(motion STATIC ${MOTION_SOURCES})
add_library(libmotion::motion ALIAS motion)

configure_file(${CMAKE_CURRENT_SOURCE_DIR}/core/version.h.in
  ${PROJECT_BINARY_DIR}/generated/libmotion/core/version.h @ONLY)

target_include_directories(motion PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(motion
  PUBLIC torch yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE PkgConfig::sndfile PkgConfig::soxr PkgConfig::xxhash)
target_compile_options(motion PRIVATE ${MOTION_WARNINGS})
if(MOTION_USE_PCH)
  target_precompile_headers(motion PRIVATE <torch/torch.h> <string> <vector> <memory>)
endif()
# The Adam update loop: no LibTorch, so no precompiled header; -fno-math-errno lets the square
# root vectorise (cpu/adam_kernel.h).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cpu/adam_kernel.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/cpu/blas_threads.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cpu/adam_kernel.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno")
