# A controller-like project outside the tree: find_package(pdcal) and link pdcal::runtime (no Ceres).
cmake_minimum_required(VERSION 3.18)
project(pdcal_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(pdcal REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE pdcal::runtime)
