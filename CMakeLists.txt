cmake_minimum_required(VERSION 3.25)
project(relock VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Robot tracking and RFID tag localization on MRPT")

option(RELOCK_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RELOCK_BUILD_APPS "Build the relock command-line application" ON)
option(RELOCK_BUILD_BENCH "Build the benchmarks in bench/" OFF)
option(RELOCK_SANITIZE "Instrument everything with AddressSanitizer + UndefinedBehaviorSanitizer (scripts/test --sanitize)" OFF)
option(RELOCK_FUZZ "Build the libFuzzer targets in tests/fuzz/ (needs clang; scripts/fuzz)" OFF)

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

# ASan + UBSan over relock's own code. UBSan does not recover, so that a
# finding fails the test that hit it instead of printing and going on. The
# system libraries (MRPT, OpenCV) stay uninstrumented: ASan still checks
# every access relock makes to memory they hand out.
set(RELOCK_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
if(RELOCK_SANITIZE)
  add_compile_options(${RELOCK_SANITIZER_FLAGS})
  add_link_options(${RELOCK_SANITIZER_FLAGS})
endif()

# libFuzzer: every object gets the fuzzer's coverage instrumentation (and
# ASan + UBSan, so that a memory error is a finding); only the targets in
# tests/fuzz/ link libFuzzer's main.
if(RELOCK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RELOCK_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz does)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link ${RELOCK_SANITIZER_FLAGS})
  add_link_options(${RELOCK_SANITIZER_FLAGS})
endif()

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

if(RELOCK_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(RELOCK_BUILD_BENCH AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt")
  add_subdirectory(bench)
endif()
