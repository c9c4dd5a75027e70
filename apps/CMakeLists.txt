find_package(CLI11 REQUIRED)
# Each subcommand lives in its own cmd_*.cpp and registers itself; no edit here is needed
# to add one.
file(GLOB MOTION_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/motion/*.cpp)
add_executable(motion_cli ${MOTION_CLI_SOURCES})
set_target_properties(motion_cli PROPERTIES OUTPUT_NAME motion RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(motion_cli PRIVATE motion CLI11::CLI11)
target_compile_options(motion_cli PRIVATE ${MOTION_WARNINGS})
motion_use_pch(motion_cli)

# The C++ client of `motion serve` shown in docs/serve.md.
add_executable(serve_client serve_client/main.cpp)
set_target_properties(serve_client PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(serve_client PRIVATE motion)
target_compile_options(serve_client PRIVATE ${MOTION_WARNINGS})
motion_use_pch(serve_client)
