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
  PRIVATE PkgConfig::sndfile PkgConfig::soxr PkgConfig::xxhash PkgConfig::sleef)
target_compile_options(motion PRIVATE ${MOTION_WARNINGS})
if(MOTION_USE_PCH)
  target_precompile_headers(motion PRIVATE <torch/torch.h> <string> <vector> <memory>)
endif()
# The Adam update loop: no LibTorch, so no precompiled header; -fno-math-errno lets the square
# root vectorise (train/adam_kernel.h).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/train/adam_kernel.cpp PROPERTIES
  SKIP_PRECOMPILE_HEADERS ON COMPILE_OPTIONS "-fno-math-errno")
# The dense layers' element-wise passes: no LibTorch either; -O3 vectorises the loops whose
# trip counts are only known at run time; SLEEF's vector tanh (nn/dense_kernel.h).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/nn/dense_kernel.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/core/parallel.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/nn/dense_kernel.cpp PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-O3")
# Boost.Beast is header-only and stays out of the public headers (libmotion/serve/*.h), so
# consumers of the installed library do not need Boost.
target_include_directories(motion SYSTEM PRIVATE ${Boost_INCLUDE_DIRS})
