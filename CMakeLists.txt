# emtc: electromagnetic tracker calibration.
#
# One CMakeLists.txt, two ways to build:
#  * plain CMake (cmake -S . -B build): the header-only library, the tools, tests and benchmarks;
#    `cmake --install` exports emtc::emtc (Eigen only) and emtc::io (adds yaml-cpp) for find_package(emtc).
#  * catkin (catkin_make in a workspace): the same, as the ROS package `emtc` (rosrun emtc emtc_fit).
cmake_minimum_required(VERSION 3.16)
project(emtc VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

set(EMTC_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR OR DEFINED CATKIN_DEVEL_PREFIX)
  set(EMTC_TOP_LEVEL ON)
endif()
option(EMTC_BUILD_TOOLS "Build emtc_fit and emtc_eval" ${EMTC_TOP_LEVEL})
option(EMTC_BUILD_TESTS "Build the GoogleTest tests" ${EMTC_TOP_LEVEL})
option(EMTC_BUILD_BENCHMARKS "Build the Google Benchmark benchmarks (bench/)" ${EMTC_TOP_LEVEL})
# The library's GoogleTest suites (with EMTC_BUILD_TESTS). scripts/run_tests.sh builds them in a
# sanitized build of their own and turns them off in the catkin build, which keeps the tests that
# need its tools, nodes or optimised code (test/CMakeLists.txt).
option(EMTC_BUILD_LIBRARY_TESTS "Build the library's GoogleTest suites" ON)
# Sanitizers for every target of this build, e.g. address,undefined (scripts/run_tests.sh, clang):
# any report fails the program, none is only printed.
set(EMTC_SANITIZE "" CACHE STRING "-fsanitize= list for every target (empty: none)")
set(EMTC_NO_SANITIZE "" CACHE STRING "-fno-sanitize= list: checks of EMTC_SANITIZE's groups left out (empty: none)")
if(EMTC_SANITIZE)
  add_compile_options(-fsanitize=${EMTC_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  if(EMTC_NO_SANITIZE)
    add_compile_options(-fno-sanitize=${EMTC_NO_SANITIZE})
  endif()
  add_link_options(-fsanitize=${EMTC_SANITIZE})
endif()

# catkin_make passes CATKIN_DEVEL_PREFIX; without it this is a plain CMake build.
set(EMTC_CATKIN OFF)
if(DEFINED CATKIN_DEVEL_PREFIX)
  set(EMTC_CATKIN ON)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp QUIET)

# --- the library -----------------------------------------------------------------------------
add_library(emtc INTERFACE)
add_library(emtc::emtc ALIAS emtc)
target_include_directories(emtc INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(emtc INTERFACE Eigen3::Eigen)
target_compile_features(emtc INTERFACE cxx_std_17)

if(yaml-cpp_FOUND)
  # File formats (CSV tables, YAML calibrations, reports): emtc::io adds yaml-cpp.
  add_library(emtc_io INTERFACE)
  add_library(emtc::io ALIAS emtc_io)
  target_link_libraries(emtc_io INTERFACE emtc yaml-cpp)
endif()

# emtc's own tools, tests and nodes compile the fitting templates once (src/fitting/, four
# translation units), not again in each of the twenty that fit or select models; and the heavy
# non-template functions (emtc/detail/compiled.hpp) once, not in each that includes them.
if(EMTC_BUILD_TOOLS OR EMTC_BUILD_TESTS OR EMTC_BUILD_BENCHMARKS OR EMTC_CATKIN)
  add_library(emtc_fitting STATIC src/fitting/local_models.cpp src/fitting/kernel_models.cpp
    src/fitting/any_model.cpp src/fitting/selection.cpp src/fitting/hand_eye.cpp src/fitting/numerics.cpp
    src/fitting/reference.cpp)
  add_library(emtc::fitting ALIAS emtc_fitting)
  target_link_libraries(emtc_fitting PUBLIC emtc)
  target_compile_definitions(emtc_fitting INTERFACE EMTC_FITTING_COMPILED)
  set_target_properties(emtc_fitting PROPERTIES POSITION_INDEPENDENT_CODE ON)  # also linked into emtc_ros (shared)
endif()

if(EMTC_CATKIN)
  set(EMTC_ROS_COMPONENTS roscpp roslib nodelet pluginlib tf2 tf2_msgs tf2_ros geometry_msgs std_msgs std_srvs diagnostic_updater rosbag_storage visualization_msgs)
  find_package(catkin REQUIRED COMPONENTS ${EMTC_ROS_COMPONENTS})
  catkin_package(INCLUDE_DIRS include LIBRARIES emtc_ros CATKIN_DEPENDS ${EMTC_ROS_COMPONENTS} DEPENDS EIGEN3)
endif()

set(EMTC_WARNINGS -Wall -Wextra -Wpedantic)

# --- tools -------------------------------------------------------------------------------------
if(EMTC_BUILD_TOOLS)
  if(NOT yaml-cpp_FOUND)
    message(FATAL_ERROR "emtc tools need yaml-cpp (Debian: libyaml-cpp-dev), or -DEMTC_BUILD_TOOLS=OFF")
  endif()
  find_package(CLI11 REQUIRED)  # the tools' command lines (Debian: libcli11-dev)
  set(EMTC_TOOLS emtc_fit emtc_eval emtc_simulate emtc_compare emtc_pair)
  # The selection benchmark is a plain-build program (README "Model selection"), not for rosrun.
  if(NOT EMTC_CATKIN)
    list(APPEND EMTC_TOOLS emtc_selection_benchmark)
  endif()
  foreach(tool ${EMTC_TOOLS})
    add_executable(${tool} nodes/tools/${tool}.cpp)
    target_link_libraries(${tool} PRIVATE emtc::io emtc::fitting CLI11::CLI11)
    target_compile_options(${tool} PRIVATE ${EMTC_WARNINGS})
  endforeach()
endif()

# --- ROS 1 (catkin only): the correction nodelet and node, the simulated tracker, the monitor ---
if(EMTC_CATKIN)
  find_package(urdfdom REQUIRED)
  add_library(emtc_ros src/ros/tf_correction_node.cpp src/ros/master_reconnect.cpp src/ros/node_config.cpp src/ros/robot_model_check.cpp
    src/ros/calibration_exchange.cpp src/ros/self_calibration_node.cpp)
  target_include_directories(emtc_ros SYSTEM PUBLIC ${catkin_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})
  target_link_libraries(emtc_ros PUBLIC emtc::io emtc::fitting ${catkin_LIBRARIES} ${urdfdom_LIBRARIES})
  target_compile_options(emtc_ros PRIVATE ${EMTC_WARNINGS})
  add_dependencies(emtc_ros ${catkin_EXPORTED_TARGETS})
  add_library(emtc_nodelets src/ros/correction_nodelet.cpp src/ros/self_calibration_nodelet.cpp)
  target_link_libraries(emtc_nodelets PRIVATE emtc_ros)
  foreach(node correction_node simulated_tracker error_monitor collect_node self_calibration_node)
    add_executable(${node} nodes/ros/${node}.cpp)
    target_link_libraries(${node} PRIVATE emtc_ros)
    target_compile_options(${node} PRIVATE ${EMTC_WARNINGS})
  endforeach()
  add_executable(emtc_ros_bench bench/ros_bench.cpp)  # bench/run_ros_bench.sh; not a test
  target_link_libraries(emtc_ros_bench PRIVATE emtc_ros)
  add_executable(emtc_tf_relay bench/tf_relay.cpp)  # the benchmark's baseline relay; not a test
  target_include_directories(emtc_tf_relay SYSTEM PRIVATE ${catkin_INCLUDE_DIRS})
  target_link_libraries(emtc_tf_relay PRIVATE ${catkin_LIBRARIES})
  # Bags (rosbag_storage): emtc_correct_bag, and --bag of emtc_pair and emtc_simulate (the plain
  # build's tools refuse --bag, naming this build).
  add_library(emtc_bag src/ros/bag_streams.cpp)
  target_link_libraries(emtc_bag PUBLIC emtc_ros)
  target_compile_options(emtc_bag PRIVATE ${EMTC_WARNINGS})
  if(EMTC_BUILD_TOOLS)
    add_executable(emtc_correct_bag nodes/ros/emtc_correct_bag.cpp)
    target_include_directories(emtc_correct_bag PRIVATE nodes/tools)  # cli.hpp
    target_link_libraries(emtc_correct_bag PRIVATE emtc_bag CLI11::CLI11)
    target_compile_options(emtc_correct_bag PRIVATE ${EMTC_WARNINGS})
    foreach(tool emtc_pair emtc_simulate)
      target_link_libraries(${tool} PRIVATE emtc_bag)
      target_compile_definitions(${tool} PRIVATE EMTC_WITH_ROSBAG=1)
    endforeach()
  endif()
endif()

# --- tests -------------------------------------------------------------------------------------
if(EMTC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()

if(EMTC_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "emtc: Google Benchmark not found, bench/ not built")
  endif()
endif()

# --- install -----------------------------------------------------------------------------------
if(EMTC_CATKIN)
  install(DIRECTORY include/emtc/ DESTINATION ${CATKIN_GLOBAL_INCLUDE_DESTINATION}/emtc)
  if(EMTC_BUILD_TOOLS)
    install(TARGETS emtc_fit emtc_eval emtc_simulate emtc_compare emtc_pair emtc_correct_bag RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  endif()
  install(TARGETS emtc_ros emtc_nodelets emtc_bag LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
  install(TARGETS correction_node simulated_tracker error_monitor collect_node self_calibration_node RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
  install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
  install(DIRECTORY data launch DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
else()
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(DIRECTORY include/emtc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(export_targets emtc)
  if(TARGET emtc_io)
    list(APPEND export_targets emtc_io)
    set_target_properties(emtc_io PROPERTIES EXPORT_NAME io)
  endif()
  install(TARGETS ${export_targets} EXPORT emtcTargets)
  install(EXPORT emtcTargets NAMESPACE emtc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/emtc)
  configure_package_config_file(cmake/emtcConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/emtcConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/emtc)
  # Header-only: the version does not depend on the architecture.
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/emtcConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/emtcConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/emtcConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/emtc)
  if(EMTC_BUILD_TOOLS)
    install(TARGETS emtc_fit emtc_eval emtc_simulate emtc_compare emtc_pair RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endif()
