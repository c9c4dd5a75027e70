# libFuzzer harnesses for the readers of outside data (docs/fuzzing.md). A project of its own,
# configured by scripts/fuzz.sh with clang: the parsers' sources are compiled here with
# -fsanitize=fuzzer-no-link,address,undefined and linked against Debian's LibTorch (built with
# GCC; both use libstdc++, so the C++ ABI matches).
cmake_minimum_required(VERSION 3.21)
project(libmotion_fuzz LANGUAGES CXX)

get_filename_component(MOTION_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
list(APPEND CMAKE_MODULE_PATH ${MOTION_ROOT}/cmake)
include(MotionFlags)
include(MotionDependencies)

set(MOTION_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)

# core/version.h, as the main project configures it, with the main project's version.
file(STRINGS ${MOTION_ROOT}/CMakeLists.txt motion_project_line REGEX "^project\\(libmotion VERSION ")
string(REGEX MATCH "([0-9]+)\\.([0-9]+)\\.([0-9]+)" PROJECT_VERSION "${motion_project_line}")
set(PROJECT_VERSION_MAJOR ${CMAKE_MATCH_1})
set(PROJECT_VERSION_MINOR ${CMAKE_MATCH_2})
set(PROJECT_VERSION_PATCH ${CMAKE_MATCH_3})
configure_file(${MOTION_ROOT}/libmotion/core/version.h.in ${PROJECT_BINARY_DIR}/generated/libmotion/core/version.h @ONLY)

# The readers and what they call, nothing else: every harness links this.
set(MOTION_FUZZ_SOURCES
  core/atomic_file.cpp core/config.cpp core/error.cpp core/limits.cpp core/line_reader.cpp
  core/parallel.cpp  # without OpenMP here: the loops run on one thread, as the fuzzers do
  core/tensor_io.cpp motion/bvh.cpp motion/clip.cpp motion/readers.cpp motion/rotations.cpp
  audio/io.cpp core/normalizer.cpp data/annotations.cpp
  # the exported-model loader, the streamer and the serve protocol (harnesses model, serve)
  audio/resample.cpp export/model.cpp export/pipeline.cpp export/skeleton.cpp export/stream.cpp
  serve/client.cpp serve/session.cpp
  # run directories (harness manifest): their manifest, the networks it names, the normalisers
  export/from_run.cpp export/spec_io.cpp linalg/cca.cpp cpu/blas_threads.cpp cpu/lstm.cpp
  motion/smoothing.cpp data/windows.cpp nn/batch_shards.cpp nn/cca_loss.cpp nn/cccae.cpp
  nn/double_dcccae.cpp nn/factory.cpp nn/frame_to_sequence.cpp nn/layers.cpp nn/network.cpp
  nn/parameter_budget.cpp nn/postfilter.cpp nn/regressor.cpp nn/run_sequence.cpp nn/weights.cpp)
list(TRANSFORM MOTION_FUZZ_SOURCES PREPEND ${MOTION_ROOT}/libmotion/)
add_library(motion_fuzz_lib STATIC ${MOTION_FUZZ_SOURCES})
target_include_directories(motion_fuzz_lib PUBLIC ${MOTION_ROOT} ${MOTION_ROOT}/tests ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(motion_fuzz_lib PUBLIC torch yaml-cpp Threads::Threads PkgConfig::sndfile PkgConfig::soxr
  nlohmann_json::nlohmann_json Boost::headers)
target_compile_options(motion_fuzz_lib PUBLIC ${MOTION_SANITIZE} -fsanitize=fuzzer-no-link)
target_link_options(motion_fuzz_lib PUBLIC -fsanitize=address,undefined)
target_precompile_headers(motion_fuzz_lib PRIVATE <torch/torch.h> <string> <vector>)

# One executable per harness: fuzz/<name>.cpp -> fuzz_<name>.
foreach(name bvh csv npy yaml audio iemocap uoe transcripts normalizer model serve manifest)
  add_executable(fuzz_${name} ${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE motion_fuzz_lib)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_precompile_headers(fuzz_${name} REUSE_FROM motion_fuzz_lib)
endforeach()
