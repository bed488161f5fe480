cmake_minimum_required(VERSION 3.20)
project(penumbra CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

# ASan + UBSan over everything we compile (scripts/sanitize.sh).
option(PENUMBRA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
if(PENUMBRA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenEXR REQUIRED)
find_package(PNG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

# The core library: scene -> traceable scene -> light pass -> maps -> eye pass.
file(GLOB PENUMBRA_CORE_SOURCES CONFIGURE_DEPENDS
  src/core/*.cpp src/scene/*.cpp src/optics/*.cpp src/geometry/*.cpp src/reference/*.cpp
  src/maps/*.cpp src/lightpass/*.cpp src/eyepass/*.cpp src/render/*.cpp)
list(FILTER PENUMBRA_CORE_SOURCES EXCLUDE REGEX "_test\\.cpp$")
add_library(penumbra_core STATIC ${PENUMBRA_CORE_SOURCES})
target_include_directories(penumbra_core PUBLIC src)
target_compile_options(penumbra_core PRIVATE -Wall -Wextra)
target_link_libraries(penumbra_core PUBLIC embree TBB::tbb)

# The edge: files in and out (scene JSON, meshes, EXR, PNG).
file(GLOB PENUMBRA_IO_SOURCES CONFIGURE_DEPENDS src/io/*.cpp)
list(FILTER PENUMBRA_IO_SOURCES EXCLUDE REGEX "_test\\.cpp$")
add_library(penumbra_io STATIC ${PENUMBRA_IO_SOURCES})
target_compile_options(penumbra_io PRIVATE -Wall -Wextra)
target_link_libraries(penumbra_io PUBLIC penumbra_core nlohmann_json::nlohmann_json
  OpenEXR::OpenEXR PNG::PNG)

file(GLOB PENUMBRA_APP_SOURCES CONFIGURE_DEPENDS src/app/*.cpp)
list(FILTER PENUMBRA_APP_SOURCES EXCLUDE REGEX "_test\\.cpp$")
add_executable(penumbra ${PENUMBRA_APP_SOURCES})
target_compile_options(penumbra PRIVATE -Wall -Wextra)
target_link_libraries(penumbra PRIVATE penumbra_io CLI11::CLI11)

enable_testing()
file(GLOB_RECURSE PENUMBRA_TEST_SOURCES CONFIGURE_DEPENDS src/*_test.cpp tests/*.cpp)
add_executable(penumbra_tests ${PENUMBRA_TEST_SOURCES})
target_link_libraries(penumbra_tests PRIVATE penumbra_io GTest::gtest GTest::gtest_main)
target_include_directories(penumbra_tests PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_definitions(penumbra_tests PRIVATE
  PENUMBRA_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  PENUMBRA_BINARY="$<TARGET_FILE:penumbra>")
add_dependencies(penumbra_tests penumbra)
include(GoogleTest)
gtest_discover_tests(penumbra_tests DISCOVERY_TIMEOUT 60)

file(GLOB PENUMBRA_BENCH_SOURCES CONFIGURE_DEPENDS bench/*.cpp)
if(PENUMBRA_BENCH_SOURCES)
  add_executable(penumbra_bench ${PENUMBRA_BENCH_SOURCES})
  target_link_libraries(penumbra_bench PRIVATE penumbra_io benchmark::benchmark benchmark::benchmark_main)
  target_include_directories(penumbra_bench PRIVATE ${CMAKE_SOURCE_DIR})
  target_compile_definitions(penumbra_bench PRIVATE PENUMBRA_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# Error against light-pass rays, adaptive against uniform sampling (prints tables).
add_executable(penumbra_adaptive_study bench/adaptive/adaptive_study.cpp)
target_link_libraries(penumbra_adaptive_study PRIVATE penumbra_io CLI11::CLI11)
target_include_directories(penumbra_adaptive_study PRIVATE ${CMAKE_SOURCE_DIR})

# libFuzzer harnesses of the scene, OBJ and PLY readers (clang; scripts/fuzz.sh).
option(PENUMBRA_FUZZ "Build the libFuzzer harnesses in fuzz/ (needs clang)" OFF)
if(PENUMBRA_FUZZ)
  add_subdirectory(fuzz)
endif()
