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
  PRIVATE PkgConfig::sndfile PkgConfig::soxr PkgConfig::xxhash SQLite::SQLite3)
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
# libmotion's parallel loops (core/parallel.h): at::parallel_for splits work only where it is
# compiled with OpenMP, as LibTorch is (Debian's libtorch_cpu runs on GCC's libgomp), so the one
# file that instantiates it is, and the library links libgomp for its GOMP_* calls. No precompiled
# header: it was made without -fopenmp. Another compiler builds the loops serial.
set(MOTION_PARALLEL_SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/core/parallel.cpp)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(${MOTION_PARALLEL_SOURCE} PROPERTIES SKIP_PRECOMPILE_HEADERS ON
    COMPILE_OPTIONS "-fopenmp")
  target_link_libraries(motion PUBLIC gomp)
else()
  set_source_files_properties(${MOTION_PARALLEL_SOURCE} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
  message(STATUS "libmotion: ${CMAKE_CXX_COMPILER_ID} is not GCC: core::parallel_for runs on one thread")
endif()

# The browser viewer (eval/viewer.h): three.js r111 from Debian's libjs-three and the page's own
# files under eval/viewer/ are compiled into the library, so `motion view` writes self-contained
# pages without a share directory or the source tree; live.js is the live mode that `motion serve`
# adds to the page (serve/live.h).
set(MOTION_THREE_JS_DIR /usr/share/javascript/three CACHE PATH "three.js r111 (Debian package libjs-three)")
set(MOTION_VIEWER_FILES
  three_min_js=${MOTION_THREE_JS_DIR}/three.min.js
  orbit_controls_js=${MOTION_THREE_JS_DIR}/examples/js/controls/OrbitControls.js
  viewer_html=${CMAKE_CURRENT_SOURCE_DIR}/eval/viewer/viewer.html
  viewer_css=${CMAKE_CURRENT_SOURCE_DIR}/eval/viewer/viewer.css
  viewer_js=${CMAKE_CURRENT_SOURCE_DIR}/eval/viewer/viewer.js
  live_js=${CMAKE_CURRENT_SOURCE_DIR}/eval/viewer/live.js)
set(MOTION_VIEWER_DEPENDS)
foreach(entry ${MOTION_VIEWER_FILES})
  string(REGEX REPLACE "^[^=]*=" "" path "${entry}")
  if(NOT EXISTS ${path})
    message(FATAL_ERROR "${path} not found: install the Debian package libjs-three (scripts/setup.sh) "
                        "or set MOTION_THREE_JS_DIR")
  endif()
  list(APPEND MOTION_VIEWER_DEPENDS ${path})
endforeach()
set(MOTION_VIEWER_ASSETS ${PROJECT_BINARY_DIR}/generated/libmotion/eval/viewer_assets.cpp)
string(REPLACE ";" "|" MOTION_VIEWER_FILES_ARG "${MOTION_VIEWER_FILES}")
add_custom_command(OUTPUT ${MOTION_VIEWER_ASSETS}
  COMMAND ${CMAKE_COMMAND} -DOUT=${MOTION_VIEWER_ASSETS} -DNAMESPACE=motion::eval::viewer_assets
          "-DFILES=${MOTION_VIEWER_FILES_ARG}" -P ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  DEPENDS ${MOTION_VIEWER_DEPENDS} ${PROJECT_SOURCE_DIR}/cmake/EmbedText.cmake
  COMMENT "Embedding the viewer's scripts" VERBATIM)
target_sources(motion PRIVATE ${MOTION_VIEWER_ASSETS})
# Plain text, no LibTorch: no precompiled header; the literals exceed ISO's 64 KiB minimum.
set_source_files_properties(${MOTION_VIEWER_ASSETS} PROPERTIES SKIP_PRECOMPILE_HEADERS ON
  COMPILE_OPTIONS "-Wno-overlength-strings")

# Boost.Beast is header-only and stays out of the public headers (libmotion/serve/*.h), so
# consumers of the installed library do not need Boost.
target_include_directories(motion SYSTEM PRIVATE ${Boost_INCLUDE_DIRS})

# The study server and statistics (libmotion/study): Boost headers and SQLite, no LibTorch in
# most of them; app.cpp includes the viewer and keeps the precompiled header.
foreach(f stats.cpp definition.cpp store.cpp analysis.cpp server.cpp)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/study/${f} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
endforeach()
