cmake_minimum_required(VERSION 3.25)
project(relock VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Robot tracking and RFID tag localization on MRPT")

option(RELOCK_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RELOCK_BUILD_APPS "Build the relock command-line application" ON)
option(RELOCK_BUILD_BENCH "Build the benchmarks in bench/" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

add_compile_options(-Wall -Wextra)

# Every dependency comes from a Debian package (see scripts/setup).
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(mrpt-obs REQUIRED)
find_package(mrpt-maps REQUIRED)
find_package(mrpt-slam REQUIRED)
find_package(mrpt-config REQUIRED)
find_package(mrpt-io REQUIRED)
# mrpt-graphs for the pose graph; mrpt-graphslam (Debian libmrpt-graphslam-dev)
# only for the header-only sparse Levenberg-Marquardt optimizer (levmarq.h).
find_package(mrpt-graphs REQUIRED)
find_package(mrpt-graphslam REQUIRED)
find_package(NLopt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

add_subdirectory(lib)

if(RELOCK_BUILD_APPS)
  find_path(TCLAP_INCLUDE_DIR tclap/CmdLine.h REQUIRED)
  add_subdirectory(app)
endif()

if(RELOCK_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

if(RELOCK_BUILD_BENCH AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt")
  add_subdirectory(bench)
endif()
