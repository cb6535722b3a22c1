# A project outside lightbake that uses the installed package, as a user's would.
cmake_minimum_required(VERSION 3.22)
project(lightbake_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(lightbake REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE lightbake::lightbake)
