# emtc tests. The library's GoogleTest suites, the tool tests and the golden outputs are plain
# ctest tests in either build; the catkin build adds the ROS tests (rostests, launch file checks:
# catkin_make run_tests). scripts/run_tests.sh builds everything once, in the catkin workspace,
# and checks the plain build by what only it has: the installed package a C++ engine consumes.
if(EMTC_BUILD_TESTS)
  find_package(GTest REQUIRED)
  # EMTC_TEST_PCH: the suites share one precompiled header of GoogleTest and emtc's headers (the
  # sanitized CI build: each suite parses and instantiates them once less; with clang, about 8 s
  # a suite). Off by default, so that a suite that forgets an include fails to compile.
  option(EMTC_TEST_PCH "Compile the test suites with one precompiled header" OFF)
  if(EMTC_TEST_PCH)
    file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/pch_owner.cpp "// the precompiled header's own translation unit\n")
    add_library(emtc_test_pch OBJECT ${CMAKE_CURRENT_BINARY_DIR}/pch_owner.cpp)
    target_link_libraries(emtc_test_pch PRIVATE emtc::io emtc::fitting GTest::gtest GTest::gtest_main)
    target_compile_options(emtc_test_pch PRIVATE ${EMTC_WARNINGS})
    target_include_directories(emtc_test_pch PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_precompile_headers(emtc_test_pch PRIVATE <gtest/gtest.h> [["emtc/emtc.hpp"]] [["emtc/fitting.hpp"]]
      [["emtc/io/calibration_yaml.hpp"]] [["emtc/io/table_csv.hpp"]] [["emtc/sim/scenarios.hpp"]]
      [["emtc/sim/reference_streams.hpp"]] [["emtc/online/self_calibrator.hpp"]] [["emtc/stream/tf_corrector.hpp"]])
  endif()
  function(emtc_add_gtest name)  # emtc_add_gtest(NAME [NO_PCH] SOURCES...)
    cmake_parse_arguments(ARG "NO_PCH" "" "" ${ARGN})
    add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
    target_link_libraries(${name} PRIVATE emtc::io emtc::fitting GTest::gtest GTest::gtest_main)
    target_compile_options(${name} PRIVATE ${EMTC_WARNINGS})
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # test_support.hpp
    if(EMTC_TEST_PCH AND NOT ARG_NO_PCH)
      target_precompile_headers(${name} REUSE_FROM emtc_test_pch)
    endif()
    add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  endfunction()

  # One translation unit per public header (ROS headers need ROS: they compile with the nodes).
  file(GLOB_RECURSE EMTC_PUBLIC_HEADERS RELATIVE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/include/emtc/*.hpp)
  set(EMTC_HEADER_TUS)
  foreach(header ${EMTC_PUBLIC_HEADERS})
    string(REPLACE "/" "_" tu ${header})
    set(tu ${CMAKE_CURRENT_BINARY_DIR}/headers/${tu}.cpp)
    file(WRITE ${tu}.in "#include \"${header}\"\n")
    configure_file(${tu}.in ${tu} COPYONLY)
    list(APPEND EMTC_HEADER_TUS ${tu})
  endforeach()

  # The metal-cart replay (minutes: a refit of the node's default model every 4 s of its use) is
  # a test of its own, started first, so that ctest -j runs it beside all the others. The catkin
  # build of run_tests.sh keeps it and nothing else of the suite (EMTC_BUILD_LIBRARY_TESTS off);
  # the sanitized build runs the rest of the suite and not it: there it would take longer than
  # all the other suites together, on the code of the suite's other replays.
  emtc_add_gtest(test_self_calibrator online/test_self_calibrator.cpp)
  set_tests_properties(test_self_calibrator PROPERTIES ENVIRONMENT "GTEST_FILTER=-SelfCalibrationReplay.AMetalCart*")
  if(NOT EMTC_BUILD_LIBRARY_TESTS)
    set_tests_properties(test_self_calibrator PROPERTIES DISABLED TRUE)
  endif()
  if(NOT EMTC_SANITIZE)
    add_test(NAME test_self_calibrator_metal COMMAND test_self_calibrator --gtest_filter=SelfCalibrationReplay.AMetalCart*
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(test_self_calibrator_metal PROPERTIES COST 100000)
  endif()

  # The library's suites, one folder per layer of include/emtc/.
  if(EMTC_BUILD_LIBRARY_TESTS)
    emtc_add_gtest(test_rotation core/test_rotation.cpp)
    emtc_add_gtest(test_pose core/test_pose.cpp)
    emtc_add_gtest(test_polynomial_basis numerics/test_polynomial_basis.cpp)
    emtc_add_gtest(test_cholesky numerics/test_cholesky.cpp)
    # Eigen's LLT, which InPlaceCholesky is on a CPU without AVX2 + FMA: the same bits.
    add_test(NAME test_cholesky_portable COMMAND test_cholesky WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(test_cholesky_portable PROPERTIES ENVIRONMENT EMTC_NO_AVX2=1)
    # And the AVX2 + FMA kernel, which a CPU without AVX-512 gets.
    add_test(NAME test_cholesky_avx2 COMMAND test_cholesky WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(test_cholesky_avx2 PROPERTIES ENVIRONMENT EMTC_NO_AVX512=1)
    emtc_add_gtest(test_gemm numerics/test_gemm.cpp)
    # Eigen's products, which the packed ones are on a CPU without AVX2 + FMA: the same bits; and
    # the AVX2 + FMA kernel, which a CPU without AVX-512 gets.
    add_test(NAME test_gemm_portable COMMAND test_gemm WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(test_gemm_portable PROPERTIES ENVIRONMENT EMTC_NO_AVX2=1)
    add_test(NAME test_gemm_avx2 COMMAND test_gemm WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(test_gemm_avx2 PROPERTIES ENVIRONMENT EMTC_NO_AVX512=1)
    emtc_add_gtest(test_volume calibration/test_volume.cpp)
    emtc_add_gtest(test_registration calibration/test_registration.cpp)
    emtc_add_gtest(test_hand_eye calibration/test_hand_eye.cpp)
    emtc_add_gtest(test_pairing reference/test_pairing.cpp)
    emtc_add_gtest(test_no_alloc calibration/test_no_alloc.cpp)
    emtc_add_gtest(test_batch calibration/test_batch.cpp)
    # The same suite on the portable code the dispatch would give a CPU without AVX2 + FMA.
    add_test(NAME test_batch_portable COMMAND test_batch WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(test_batch_portable PROPERTIES ENVIRONMENT EMTC_NO_AVX2=1)
    # And on the AVX2 + FMA kernels a CPU without AVX-512 would be given.
    add_test(NAME test_batch_avx2 COMMAND test_batch WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(test_batch_avx2 PROPERTIES ENVIRONMENT EMTC_NO_AVX512=1)
    emtc_add_gtest(test_compile calibration/test_compile.cpp)
    emtc_add_gtest(test_polynomial_fit models/test_polynomial_fit.cpp)
    emtc_add_gtest(test_models models/test_models.cpp)
    emtc_add_gtest(test_model_contract models/test_model_contract.cpp)
    emtc_add_gtest(test_selection selection/test_selection.cpp)
    emtc_add_gtest(test_robust_selection selection/test_robust_selection.cpp)
    emtc_add_gtest(test_gp models/test_gp.cpp)
    emtc_add_gtest(test_io io/test_io.cpp)
    emtc_add_gtest(test_tf_corrector stream/test_tf_corrector.cpp)
    emtc_add_gtest(test_tf_corrector_no_alloc stream/test_tf_corrector_no_alloc.cpp)
    emtc_add_gtest(test_frame_mappings stream/test_frame_mappings.cpp)
    emtc_add_gtest(test_sim sim/test_sim.cpp)
    # Model selection and the self-calibrator on threads (also run under ThreadSanitizer).
    emtc_add_gtest(test_threads threads/test_threads.cpp)
  endif()
  # Every public header compiles alone, and the float templates instantiate (one TU each). A
  # compile check, so not in a sanitized build: the catkin build of run_tests.sh keeps it. (Moved
  # into the sanitized clang build, where the sanitizers instrument what it emits, it made CI's
  # run 1.5 min longer and took 2.7 min more CPU: session 46.)
  if(NOT EMTC_SANITIZE)
    emtc_add_gtest(test_headers NO_PCH headers/test_float_instantiation.cpp ${EMTC_HEADER_TUS})
    # The instantiations must compile and run, not be fast (-O0 halves its build).
    target_compile_options(test_headers PRIVATE -O0)
  endif()
endif()

if(EMTC_BUILD_TOOLS)
  emtc_add_gtest(test_tools NO_PCH tools/test_tools.cpp)  # (definitions of its own)
  target_compile_definitions(test_tools PRIVATE
    EMTC_FIT_EXE="$<TARGET_FILE:emtc_fit>" EMTC_EVAL_EXE="$<TARGET_FILE:emtc_eval>"
    EMTC_SIMULATE_EXE="$<TARGET_FILE:emtc_simulate>" EMTC_COMPARE_EXE="$<TARGET_FILE:emtc_compare>"
    EMTC_PAIR_EXE="$<TARGET_FILE:emtc_pair>"
    EMTC_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  add_dependencies(test_tools emtc_fit emtc_eval emtc_simulate emtc_compare emtc_pair)
endif()

if(EMTC_CATKIN)
  # The node's parameter reading, without a roscore.
  catkin_add_gtest(test_node_config ros/test_node_config.cpp)
  target_link_libraries(test_node_config emtc_ros GTest::gtest_main)
  # rostests: a real roscore, the node, real tf2 listeners (catkin_make run_tests).
  find_package(rostest REQUIRED)
  find_package(tf2_ros REQUIRED)
  add_rostest_gtest(test_correction_ros rostest/correction.test rostest/test_correction_ros.cpp)
  target_include_directories(test_correction_ros SYSTEM PRIVATE ${tf2_ros_INCLUDE_DIRS})
  target_link_libraries(test_correction_ros emtc_ros ${tf2_ros_LIBRARIES})
  add_dependencies(test_correction_ros correction_node)
  # The same test binary against the node running the bundled --model auto calibration (an RBF).
  add_rostest(rostest/correction_rbf.test DEPENDENCIES test_correction_ros)
  # And under /use_sim_time, the test driving /clock (restarts, stamps ahead of it).
  add_rostest(rostest/correction_sim_time.test DEPENDENCIES test_correction_ros)
  # Every launch file loads (substitutions, args, packages), in both modes of correction.launch.
  find_package(roslaunch REQUIRED)
  roslaunch_add_file_check(${PROJECT_SOURCE_DIR}/launch/demo.launch)
  roslaunch_add_file_check(${PROJECT_SOURCE_DIR}/launch/self_calibration_demo.launch)
  foreach(standalone true false)
    roslaunch_add_file_check(${PROJECT_SOURCE_DIR}/launch/correction.launch calibration:=x.yaml
      sensors:=${PROJECT_SOURCE_DIR}/test/rostest/sensors.yaml tracker_frame:=tracker standalone:=${standalone})
  endforeach()
  roslaunch_add_file_check(${PROJECT_SOURCE_DIR}/launch/collect.launch table:=t.csv stations:=s.csv
    tracker_frame:=tracker sensor_frame:=sensor_1)
  # Pose streams from bags, and emtc_simulate --bag | emtc_pair --bag (no roscore).
  if(TARGET emtc_correct_bag)
    catkin_add_gtest(test_bag_streams ros/test_bag_streams.cpp)
    target_link_libraries(test_bag_streams emtc_bag GTest::gtest_main)
    target_compile_definitions(test_bag_streams PRIVATE EMTC_SIMULATE_EXE="$<TARGET_FILE:emtc_simulate>" EMTC_PAIR_EXE="$<TARGET_FILE:emtc_pair>")
    add_dependencies(test_bag_streams emtc_simulate emtc_pair)
  endif()
  # emtc_correct_bag against the node playing the same bag.
  if(TARGET emtc_correct_bag)
    add_rostest_gtest(test_correct_bag_ros rostest/correct_bag.test rostest/test_correct_bag_ros.cpp)
    target_link_libraries(test_correct_bag_ros emtc_bag)
    target_compile_definitions(test_correct_bag_ros PRIVATE EMTC_CORRECT_BAG_EXE="$<TARGET_FILE:emtc_correct_bag>")
    add_dependencies(test_correct_bag_ros emtc_correct_bag correction_node)
  endif()
  # Self-calibration: swaps, kill -9, bad parameters (a real roscore, the nodelets in one manager).
  add_rostest_gtest(test_self_calibration_ros rostest/self_calibration.test rostest/test_self_calibration_ros.cpp)
  target_link_libraries(test_self_calibration_ros emtc_ros)
  target_compile_definitions(test_self_calibration_ros PRIVATE EMTC_SELF_CALIBRATION_NODE_EXE="$<TARGET_FILE:self_calibration_node>")
  add_dependencies(test_self_calibration_ros self_calibration_node simulated_tracker emtc_nodelets)
  add_rostest_gtest(test_collect_ros rostest/collect.test rostest/test_collect_ros.cpp)
  target_link_libraries(test_collect_ros emtc_ros)
  target_compile_definitions(test_collect_ros PRIVATE EMTC_COLLECT_NODE_EXE="$<TARGET_FILE:collect_node>")
  add_dependencies(test_collect_ros collect_node)
endif()

if(EMTC_BUILD_TOOLS)
  # euler mode against an independent numpy implementation of the seed's method, through the tools.
  # Debian's python3 (with python3-numpy), not a pyenv one that may come first on PATH.
  foreach(order 1 2 3 4 5)
    add_test(NAME seed_reference_order${order} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/seed_reference.py
      $<TARGET_FILE:emtc_fit> $<TARGET_FILE:emtc_eval>
      ${PROJECT_SOURCE_DIR}/data/cave_calibration.csv ${PROJECT_SOURCE_DIR}/data/cave_validation.csv
      ft ${order} ${CMAKE_CURRENT_BINARY_DIR}/seed_reference_order${order})
  endforeach()
  # The tools' outputs on the bundled tables and every simulated scenario, byte for byte against
  # those of f85cff0 (test/golden/golden.py), one test per table so that ctest -j runs them side by side.
  foreach(group bundled cave aurora random-orientation dense)
    add_test(NAME golden_${group} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/golden/golden.py check
      $<TARGET_FILE_DIR:emtc_fit> ${CMAKE_CURRENT_SOURCE_DIR}/golden/expected ${group})
  endforeach()
  # The plotting script draws the seed's four figures from emtc_eval --residuals output.
  add_test(NAME plot_residuals_draws_figures COMMAND ${CMAKE_COMMAND}
    -DFIT=$<TARGET_FILE:emtc_fit> -DEVAL=$<TARGET_FILE:emtc_eval> -DDATA=${PROJECT_SOURCE_DIR}/data
    -DPLOT=${PROJECT_SOURCE_DIR}/scripts/plot_residuals.py -DWORK=${CMAKE_CURRENT_BINARY_DIR}/plot_residuals
    -P ${CMAKE_CURRENT_SOURCE_DIR}/plot_residuals.cmake)
endif()

if(NOT EMTC_CATKIN AND NOT EMTC_SANITIZE)  # (run_tests.sh checks the package unsanitized)
  # An engine's own CMake project, consuming emtc by find_package after install and by add_subdirectory.
  add_test(NAME consumer_find_package COMMAND ${CMAKE_COMMAND}
    -DEMTC_SOURCE=${PROJECT_SOURCE_DIR} -DEMTC_BUILD=${PROJECT_BINARY_DIR}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_find_package -DMODE=find_package
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
  add_test(NAME consumer_add_subdirectory COMMAND ${CMAKE_COMMAND}
    -DEMTC_SOURCE=${PROJECT_SOURCE_DIR} -DEMTC_BUILD=${PROJECT_BINARY_DIR}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer_add_subdirectory -DMODE=add_subdirectory
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
endif()
