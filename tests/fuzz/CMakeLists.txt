# libFuzzer targets (RELOCK_FUZZ=ON, clang): fuzz_<target> for each target of
# fuzz_inputs.cpp. scripts/fuzz builds and runs them.
#
# They link the readers' closure of librelock only (the objects a link of
# fuzz_inputs.cpp against librelock pulls in: the readers, and the option
# structs' load/validate code of the algorithms a run .ini configures), so
# that the instrumented clang build compiles 40 of librelock's sources, not
# all. A source missing here is a link error, never a silent gap.
set(relock_fuzz_sources
  core/antenna.cpp core/error.cpp core/files.cpp core/ini_section.cpp core/interrupt.cpp core/odometry.cpp core/tag.cpp
  core/trajectory.cpp
  io/antennas_ini.cpp io/carmen.cpp io/csv.cpp io/csv_recording.cpp io/map_loader.cpp io/odometry_csv.cpp
  io/png_file.cpp io/rawlog_info.cpp io/rawlog_reader.cpp io/mrpt_motion_noise.cpp io/rawlog_writer.cpp io/reads_csv.cpp io/scans_csv.cpp
  io/tags_csv.cpp io/tum.cpp
  correction/drift_correction.cpp eval/relations.cpp eval/statistics.cpp pipeline/run_options.cpp
  rfid/global_start.cpp rfid/holographic.cpp rfid/isar_sar.cpp rfid/multipath.cpp rfid/pose_fit.cpp rfid/reference_tags.cpp
  rfid/segment_pose_estimator.cpp rfid/tag_estimate.cpp rfid/tag_reads.cpp rfid/unwrap.cpp
  rfid/window_smoother.cpp
  sim/scenario.cpp tracking/filter_options.cpp tracking/fusion_options.cpp)
list(TRANSFORM relock_fuzz_sources PREPEND ${PROJECT_SOURCE_DIR}/lib/relock/)
# fuzz_inputs.cpp once for all targets.
add_library(relock_fuzz_readers STATIC ${relock_fuzz_sources} fuzz_inputs.cpp)
target_include_directories(relock_fuzz_readers PUBLIC ${PROJECT_SOURCE_DIR}/lib)
target_include_directories(relock_fuzz_readers SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(relock_fuzz_readers
  PUBLIC relock_mrpt mrpt::maps mrpt::obs mrpt::config mrpt::io mrpt::slam mrpt::bayes Eigen3::Eigen NLopt::nlopt
         nlohmann_json::nlohmann_json ${OpenCV_LIBS})

foreach(target text ini carmen map rawlog)
  add_executable(fuzz_${target} fuzz_target.cpp)
  target_compile_definitions(fuzz_${target} PRIVATE RELOCK_FUZZ_FEED=feed_${target})
  target_link_libraries(fuzz_${target} PRIVATE relock_fuzz_readers)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()
