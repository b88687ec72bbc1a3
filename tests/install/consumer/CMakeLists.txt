# A program outside the source tree that uses an installed SuperNCN: find_package(superncn), the matcher facade.
cmake_minimum_required(VERSION 3.18)
project(superncn_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(superncn 0.1 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS imgcodecs)
add_executable(extract_one extract_one.cc)
target_link_libraries(extract_one PRIVATE superncn::superncn_matcher opencv_imgcodecs)
