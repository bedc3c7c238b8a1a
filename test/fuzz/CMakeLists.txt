# emtc fuzzers (libFuzzer, clang): a project of its own, built by scripts/fuzz.sh with
# CMAKE_CXX_COMPILER=clang++, AddressSanitizer and UndefinedBehaviorSanitizer. Each harness
# asserts invariants (fuzz_support.hpp), not just "no crash"; seed corpora are in corpus/NAME.
cmake_minimum_required(VERSION 3.16)
project(emtc_fuzz CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzzers need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(urdfdom REQUIRED)
find_package(console_bridge REQUIRED)  # (urdfdom's logging, silenced by fuzz_urdf_check)
set(EMTC_INCLUDE ${CMAKE_CURRENT_SOURCE_DIR}/../../include)
# -O2 (Eigen at -O1 under ASan runs a format-1 physics read 400 times slower than natively, which
# libFuzzer reports as a timeout) and no recovery: any sanitizer report is a crash libFuzzer keeps.
set(EMTC_FUZZ_FLAGS -O2 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
    -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/coverage_ignore.txt)
function(emtc_add_fuzzer name)
  add_executable(${name} ${ARGN})
  set_source_files_properties(${ARGN} PROPERTIES OBJECT_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/coverage_ignore.txt)
  target_include_directories(${name} PRIVATE ${EMTC_INCLUDE})
  target_compile_options(${name} PRIVATE ${EMTC_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE Eigen3::Eigen yaml-cpp)
endfunction()
emtc_add_fuzzer(fuzz_table_csv fuzz_table_csv.cpp)
emtc_add_fuzzer(fuzz_calibration_yaml fuzz_calibration_yaml.cpp)
emtc_add_fuzzer(fuzz_pose_stream fuzz_pose_stream.cpp)
emtc_add_fuzzer(fuzz_tf_corrector fuzz_tf_corrector.cpp)
emtc_add_fuzzer(fuzz_urdf_check fuzz_urdf_check.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../../src/ros/robot_model_check.cpp)
target_include_directories(fuzz_urdf_check SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})
target_link_libraries(fuzz_urdf_check PRIVATE ${urdfdom_LIBRARIES} console_bridge::console_bridge)
