# libFuzzer harnesses for the readers at the edge (clang only): scripts/fuzz.sh builds and runs
# them. The readers are compiled again here with the fuzzer's coverage and the sanitizers.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PENUMBRA_FUZZ needs clang (CXX=clang++)")
endif()
set(PENUMBRA_FUZZ_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer -g)
add_library(penumbra_readers_fuzz STATIC
  ${CMAKE_SOURCE_DIR}/src/io/scene_parser.cpp
  ${CMAKE_SOURCE_DIR}/src/io/mesh_io.cpp
  ${CMAKE_SOURCE_DIR}/src/io/input_limits.cpp
  ${CMAKE_SOURCE_DIR}/src/scene/options.cpp)
target_include_directories(penumbra_readers_fuzz PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_compile_options(penumbra_readers_fuzz PUBLIC ${PENUMBRA_FUZZ_FLAGS}
  PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(penumbra_readers_fuzz PUBLIC -fsanitize=address,undefined)
target_link_libraries(penumbra_readers_fuzz PUBLIC nlohmann_json::nlohmann_json)
foreach(name scene_parser obj_reader ply_reader)
  add_executable(fuzz_${name} ${name}_fuzzer.cpp)
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${name} PRIVATE penumbra_readers_fuzz)
endforeach()
