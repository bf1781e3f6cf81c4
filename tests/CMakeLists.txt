include(GoogleTest)

add_executable(relock_tests
  test_util.cpp
  tracking/recording.cpp
  core/ini_section_test.cpp
  core/trajectory_test.cpp
  core/files_test.cpp
  io/carmen_test.cpp
  io/csv_recording_test.cpp
  io/map_loader_test.cpp
  io/rawlog_test.cpp
  io/text_formats_test.cpp
  io/mrpt_motion_noise_test.cpp
  pipeline/run_options_test.cpp
  pipeline/run_test.cpp
  pipeline/recording_health_test.cpp
  pipeline/faults_test.cpp
  pipeline/tracker_feed_test.cpp
  sim/simulator_test.cpp
  rfid/phase_relock_test.cpp
  rfid/multipath_test.cpp
  rfid/phase_filter_test.cpp
  tracking/phase_filter_track_test.cpp
  rfid/pose_fit_test.cpp
  rfid/segment_information_test.cpp
  rfid/prediction_covariance_test.cpp
  rfid/unwrap_test.cpp
  rfid/corridor_bench_test.cpp
  rfid/tag_localization_test.cpp
  lidar/graph_slam_test.cpp
  lidar/icp_slam_test.cpp
  lidar/distance_transform_test.cpp
  lidar/likelihood_grid_test.cpp
  lidar/scan_map_agreement_test.cpp
  correction/drift_correction_test.cpp
  correction/trajectory_refinement_test.cpp
  report/line_plot_test.cpp
  report/map_canvas_test.cpp
  report/tag_figures_test.cpp
  eval/relations_test.cpp
  eval/trajectory_metrics_test.cpp
  eval/track_agreement_test.cpp
  tracking/trackers_test.cpp
  tracking/map_origin_test.cpp
  tracking/rfid_tracker_test.cpp
  tracking/isar_tracker_test.cpp
  tracking/fused_tracker_test.cpp
  tracking/sensor_model_test.cpp
  app/cli_test.cpp
  fuzz/fuzz_inputs.cpp
  fuzz/regressions_test.cpp
  app/interrupt_test.cpp
  app/round_trip_test.cpp
  app/robustness_test.cpp
)
target_include_directories(relock_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(relock_tests PRIVATE relock::relock GTest::gtest_main nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(relock_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(relock_tests PRIVATE
  RELOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RELOCK_BINARY_DIR="${PROJECT_BINARY_DIR}"
  RELOCK_MRPT_PLUGIN="$<TARGET_FILE:relock_mrpt>")
if(RELOCK_BUILD_APPS)
  add_dependencies(relock_tests relock_app)
  target_compile_definitions(relock_tests PRIVATE RELOCK_APP="$<TARGET_FILE:relock_app>")
endif()
if(RELOCK_SANITIZE)
  # MRPT's rawlog-edit is not instrumented; the instrumented plugin it loads
  # needs the sanitizer runtimes loaded first (test::rawlog_edit()).
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE asan_runtime
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libubsan.so OUTPUT_VARIABLE ubsan_runtime
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  target_compile_definitions(relock_tests PRIVATE RELOCK_SANITIZER_PRELOAD="${asan_runtime}:${ubsan_runtime}")
endif()
gtest_discover_tests(relock_tests DISCOVERY_TIMEOUT 60)
