# Benchmarks: bench/<name>_bench.cpp -> bench_<name> (Google Benchmark). A Python/PyTorch
# counterpart, where one exists, sits beside it as <name>_bench.py; bench/<name>_bench.sh runs both
# in one go, and bench/run_all.sh runs every script in turn. Results: docs/performance.md.
file(GLOB MOTION_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${MOTION_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_bench$" "" name ${name})
  add_executable(bench_${name} ${src})
  set_target_properties(bench_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  target_link_libraries(bench_${name} PRIVATE motion benchmark::benchmark)
  motion_use_pch(bench_${name})
endforeach()
