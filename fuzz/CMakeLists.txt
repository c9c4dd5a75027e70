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

# The readers and what they call, nothing else: every harness links this.
set(MOTION_FUZZ_SOURCES
  core/atomic_file.cpp core/config.cpp core/error.cpp core/limits.cpp core/line_reader.cpp
  core/tensor_io.cpp motion/bvh.cpp motion/clip.cpp motion/readers.cpp motion/rotations.cpp
  audio/io.cpp core/normalizer.cpp data/annotations.cpp)
list(TRANSFORM MOTION_FUZZ_SOURCES PREPEND ${MOTION_ROOT}/libmotion/)
add_library(motion_fuzz_lib STATIC ${MOTION_FUZZ_SOURCES})
target_include_directories(motion_fuzz_lib PUBLIC ${MOTION_ROOT} ${MOTION_ROOT}/tests)
target_link_libraries(motion_fuzz_lib PUBLIC torch yaml-cpp Threads::Threads PkgConfig::sndfile)
target_compile_options(motion_fuzz_lib PUBLIC ${MOTION_SANITIZE} -fsanitize=fuzzer-no-link)
target_link_options(motion_fuzz_lib PUBLIC -fsanitize=address,undefined)
target_precompile_headers(motion_fuzz_lib PRIVATE <torch/torch.h> <string> <vector>)

# One executable per harness: fuzz/<name>.cpp -> fuzz_<name>.
foreach(name bvh csv npy yaml audio iemocap uoe transcripts normalizer)
  add_executable(fuzz_${name} ${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE motion_fuzz_lib)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_precompile_headers(fuzz_${name} REUSE_FROM motion_fuzz_lib)
endforeach()
