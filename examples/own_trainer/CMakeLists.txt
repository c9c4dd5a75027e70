# A trainer of one's own built against an installed libmotion (docs/library.md):
#   cmake -S examples/own_trainer -B B -DCMAKE_PREFIX_PATH=PREFIX && cmake --build B
cmake_minimum_required(VERSION 3.21)
project(libmotion_own_trainer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(libmotion 0.1 REQUIRED)
add_executable(own_trainer main.cpp)
target_link_libraries(own_trainer PRIVATE libmotion::motion)
