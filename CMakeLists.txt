cmake_minimum_required(VERSION 3.22)
project(rgbd_dds_slam VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(ProjectOptions)
include(Sanitizers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d video calib3d)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# The data folder shared beside the checkout; tests read it from here.
set(RGBD_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder with the TUM window and recordings")

add_subdirectory(common)
# The wire contract and the agent build in every configuration (the robot's
# agent-only build included).
foreach(part idl sensor_agent)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
if(NOT RGBD_AGENT_ONLY)
  find_package(Ceres 2.1 REQUIRED)
  add_subdirectory(slam_server)
  add_subdirectory(map_server)
  add_subdirectory(clients)
endif()

if(RGBD_BUILD_TESTS AND NOT RGBD_AGENT_ONLY)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(RGBD_FUZZ AND NOT RGBD_AGENT_ONLY)
  add_subdirectory(tests/fuzz)
endif()
