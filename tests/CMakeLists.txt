find_package(Catch2 2 REQUIRED)
find_program(MOTION_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT MOTION_PYTHON)
  find_program(MOTION_PYTHON python3)
endif()

add_library(motion_catch_main OBJECT catch_main.cpp)
target_link_libraries(motion_catch_main PUBLIC Catch2::Catch2)
target_include_directories(motion_catch_main PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})

# One Catch2 executable per library domain: tests/<domain>/*_test.cpp -> test_<domain>.
# CTest runs every test case of each domain in one entry; long runs live in scripts/ and bench/,
# not here. `--warn NoTests` makes a program that selects nothing a failure, not an empty pass.
file(GLOB MOTION_TEST_DOMAINS LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}
     CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(domain ${MOTION_TEST_DOMAINS})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${domain}/*_test.cpp)
  if(NOT IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${domain} OR NOT sources)
    continue()
  endif()
  set(target test_${domain})
  add_executable(${target} ${sources} $<TARGET_OBJECTS:motion_catch_main>)
  target_link_libraries(${target} PRIVATE motion Catch2::Catch2)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE
    MOTION_TEST_FIXTURES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fixtures"
    MOTION_PYTHON="${MOTION_PYTHON}"
    MOTION_CLI="${PROJECT_BINARY_DIR}/bin/motion")
  target_compile_options(${target} PRIVATE ${MOTION_WARNINGS})
  motion_use_pch(${target})
  add_test(NAME unit.${domain} COMMAND ${target} --order lex --warn NoTests)
  set_tests_properties(unit.${domain} PROPERTIES LABELS "unit;${domain}" TIMEOUT 900
    SKIP_RETURN_CODE 77)
endforeach()

# The fuzz replay's config harness reads the recipes' configurations too
# (tests/common/fuzz_targets_config.h).
foreach(recipe ch3_head_waveform ch4_head_lstm ch5_body_ddcccae)
  if(NOT TARGET motion_recipe_${recipe})
    message(FATAL_ERROR "the tests need the recipes (MOTION_BUILD_RECIPES=ON): test_fuzz links motion_recipe_${recipe}")
  endif()
  target_link_libraries(test_fuzz PRIVATE motion_recipe_${recipe})
endforeach()

# CLI smoke tests: tests/cli/*_test.sh, run with MOTION (the executable), MOTION_PYTHON,
# MOTION_SOURCE_DIR and a private scratch folder. A script exits 77 ("skipped") when a reference
# tool is missing and MOTION_ALLOW_SKIP=1 (tests/cli/common.sh); without it, it fails.
file(GLOB MOTION_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*_test.sh)
foreach(script ${MOTION_CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli.${name} COMMAND bash ${script})
  set_tests_properties(cli.${name} PROPERTIES LABELS "cli" TIMEOUT 900 SKIP_RETURN_CODE 77
    ENVIRONMENT "MOTION=${PROJECT_BINARY_DIR}/bin/motion;MOTION_PYTHON=${MOTION_PYTHON};MOTION_SOURCE_DIR=${PROJECT_SOURCE_DIR};MOTION_SCRATCH=${CMAKE_CURRENT_BINARY_DIR}/scratch/${name};MOTION_BUILD_DIR=${PROJECT_BINARY_DIR}")
endforeach()

# The consumer project: install libmotion into a private prefix, then build and run a project
# that uses find_package(libmotion).
add_test(NAME consumer.find_package
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/consumer)
set_tests_properties(consumer.find_package PROPERTIES LABELS "consumer" TIMEOUT 900)

# The library as a user composes it: examples/own_trainer built against the installed libmotion,
# trained, exported and run by the installed `motion synth` (docs/library.md).
add_test(NAME example.own_trainer
  COMMAND bash ${PROJECT_SOURCE_DIR}/examples/own_trainer/run.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/own_trainer)
set_tests_properties(example.own_trainer PROPERTIES LABELS "consumer" TIMEOUT 900
  ENVIRONMENT "MOTION_PYTHON=${MOTION_PYTHON}")

# Installed programs stand alone: the installed ch3 recipe runs its installed tiny.yaml with the
# source and build trees hidden (tests/install/standalone.sh).
if(TARGET ch3_head_waveform AND TARGET motion_cli)
  add_test(NAME install.standalone
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/standalone.sh ${PROJECT_BINARY_DIR}
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(install.standalone PROPERTIES LABELS "install" TIMEOUT 900
    SKIP_RETURN_CODE 77)
endif()
