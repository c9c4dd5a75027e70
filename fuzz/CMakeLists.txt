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

# The config harness reads through every configuration struct, the recipes' included: their
# readers sit beside the code they configure, so it links the rest of the library and the
# recipes' sources (the linker keeps what the readers reach). Built only for fuzz_config.
file(GLOB_RECURSE MOTION_FUZZ_REST CONFIGURE_DEPENDS ${MOTION_ROOT}/libmotion/*.cpp)
list(REMOVE_ITEM MOTION_FUZZ_REST ${MOTION_FUZZ_SOURCES})
file(GLOB MOTION_FUZZ_RECIPES CONFIGURE_DEPENDS ${MOTION_ROOT}/recipes/common/*.cpp
  ${MOTION_ROOT}/recipes/head/*.cpp ${MOTION_ROOT}/recipes/ch*/*.cpp)
list(FILTER MOTION_FUZZ_RECIPES EXCLUDE REGEX "/main\\.cpp$")
# The viewer's embedded scripts, generated as libmotion/CMakeLists.txt does.
set(MOTION_THREE_JS_DIR /usr/share/javascript/three CACHE PATH "three.js r111 (Debian package libjs-three)")
set(MOTION_FUZZ_VIEWER_FILES
  three_min_js=${MOTION_THREE_JS_DIR}/three.min.js
  orbit_controls_js=${MOTION_THREE_JS_DIR}/examples/js/controls/OrbitControls.js
  viewer_html=${MOTION_ROOT}/libmotion/eval/viewer/viewer.html
  viewer_css=${MOTION_ROOT}/libmotion/eval/viewer/viewer.css
  viewer_js=${MOTION_ROOT}/libmotion/eval/viewer/viewer.js
  live_js=${MOTION_ROOT}/libmotion/eval/viewer/live.js)
set(MOTION_FUZZ_VIEWER_DEPENDS ${MOTION_FUZZ_VIEWER_FILES})
list(TRANSFORM MOTION_FUZZ_VIEWER_DEPENDS REPLACE "^[^=]*=" "")
set(MOTION_FUZZ_VIEWER_ASSETS ${PROJECT_BINARY_DIR}/generated/libmotion/eval/viewer_assets.cpp)
string(REPLACE ";" "|" MOTION_FUZZ_VIEWER_ARG "${MOTION_FUZZ_VIEWER_FILES}")
add_custom_command(OUTPUT ${MOTION_FUZZ_VIEWER_ASSETS}
  COMMAND ${CMAKE_COMMAND} -DOUT=${MOTION_FUZZ_VIEWER_ASSETS} -DNAMESPACE=motion::eval::viewer_assets
          "-DFILES=${MOTION_FUZZ_VIEWER_ARG}" -P ${MOTION_ROOT}/cmake/EmbedText.cmake
  DEPENDS ${MOTION_FUZZ_VIEWER_DEPENDS} ${MOTION_ROOT}/cmake/EmbedText.cmake VERBATIM)
add_library(motion_fuzz_rest STATIC EXCLUDE_FROM_ALL ${MOTION_FUZZ_REST} ${MOTION_FUZZ_RECIPES}
  ${MOTION_FUZZ_VIEWER_ASSETS})
find_package(CLI11 REQUIRED)
target_link_libraries(motion_fuzz_rest PUBLIC motion_fuzz_lib spdlog::spdlog CLI11::CLI11 PkgConfig::xxhash
  SQLite::SQLite3)
target_compile_definitions(motion_fuzz_rest PRIVATE MOTION_RECIPE_SOURCE_DIR="${MOTION_ROOT}/recipes")
target_precompile_headers(motion_fuzz_rest REUSE_FROM motion_fuzz_lib)
set_source_files_properties(${MOTION_FUZZ_VIEWER_ASSETS} ${MOTION_ROOT}/libmotion/cpu/adam_kernel.cpp
  PROPERTIES SKIP_PRECOMPILE_HEADERS ON)

# One executable per harness: fuzz/<name>.cpp -> fuzz_<name>.
foreach(name bvh csv npy yaml audio iemocap uoe transcripts normalizer model serve manifest pipeline config)
  add_executable(fuzz_${name} ${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE motion_fuzz_lib)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_precompile_headers(fuzz_${name} REUSE_FROM motion_fuzz_lib)
endforeach()
target_link_libraries(fuzz_config PRIVATE motion_fuzz_rest)
