# Recipes: one executable per thesis chapter (recipes/chN_*/main.cpp and the other sources of its
# folder), sharing the start-up and stage runner in recipes/common (all three recipes) and the
# waveform embeddings in recipes/head (the head-motion recipes, chapters 3 and 4). Each recipe
# folder holds its YAML and a README citing the chapter.
include(GNUInstallDirs)
file(GLOB MOTION_RECIPE_COMMON CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp)
find_package(CLI11 REQUIRED)
add_library(motion_recipe_common STATIC ${MOTION_RECIPE_COMMON})
target_link_libraries(motion_recipe_common PUBLIC motion PRIVATE CLI11::CLI11)
target_include_directories(motion_recipe_common PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(motion_recipe_common PUBLIC MOTION_RECIPE_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_options(motion_recipe_common PRIVATE ${MOTION_WARNINGS})
motion_use_pch(motion_recipe_common)

file(GLOB MOTION_RECIPE_HEAD CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/head/*.cpp)
add_library(motion_recipe_head STATIC ${MOTION_RECIPE_HEAD})
target_link_libraries(motion_recipe_head PUBLIC motion_recipe_common)
target_compile_options(motion_recipe_head PRIVATE ${MOTION_WARNINGS})
motion_use_pch(motion_recipe_head)

file(GLOB MOTION_RECIPE_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ch*)
foreach(dir ${MOTION_RECIPE_DIRS})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/main.cpp)
    get_filename_component(name ${dir} NAME)
    # The chapter's stages and configuration reader as a library (motion_recipe_<name>, which
    # the config fuzz replay links: tests/fuzz/replay_test.cpp), its main.cpp as the program.
    file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cpp)
    list(REMOVE_ITEM sources ${dir}/main.cpp)
    add_library(motion_recipe_${name} STATIC ${sources})
    target_link_libraries(motion_recipe_${name} PUBLIC motion_recipe_common)
    if(name MATCHES "_head_")
      target_link_libraries(motion_recipe_${name} PUBLIC motion_recipe_head)
    endif()
    target_compile_options(motion_recipe_${name} PRIVATE ${MOTION_WARNINGS})
    motion_use_pch(motion_recipe_${name})
    add_executable(${name} ${dir}/main.cpp)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
    target_link_libraries(${name} PRIVATE motion_recipe_${name})
    target_compile_options(${name} PRIVATE ${MOTION_WARNINGS})
    motion_use_pch(${name})
    # Installed: PREFIX/bin/<recipe> finds its YAML and models/ in PREFIX/share/libmotion.
    install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    install(DIRECTORY ${dir}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/libmotion/recipes/${name}
      FILES_MATCHING PATTERN "*.yaml" PATTERN "*.md")
  endif()
endforeach()
