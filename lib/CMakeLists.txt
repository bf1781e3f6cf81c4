# librelock_mrpt.so: relock's MRPT classes (CObservationRFIDPhase), a plugin
# that MRPT's own tools load with `-p` to read relock rawlogs.
add_library(relock_mrpt SHARED relock/io/observation_rfid_phase.cpp)
target_include_directories(relock_mrpt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(relock_mrpt PUBLIC mrpt::obs)
set_target_properties(relock_mrpt PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})

add_library(relock STATIC
  relock/core/antenna.cpp
  relock/core/concurrency.cpp
  relock/core/error.cpp
  relock/core/files.cpp
  relock/core/interrupt.cpp
  relock/core/ini_section.cpp
  relock/core/odometry.cpp
  relock/core/read_log.cpp
  relock/core/tag.cpp
  relock/core/trajectory.cpp
  relock/io/antennas_ini.cpp
  relock/io/carmen.cpp
  relock/io/csv.cpp
  relock/io/csv_recording.cpp
  relock/io/map_loader.cpp
  relock/io/odometry_csv.cpp
  relock/io/png_file.cpp
  relock/io/rawlog_info.cpp
  relock/io/rawlog_reader.cpp
  relock/io/mrpt_motion_noise.cpp
  relock/io/rawlog_writer.cpp
  relock/io/reads_csv.cpp
  relock/io/scans_csv.cpp
  relock/io/tag_results_csv.cpp
  relock/io/tags_csv.cpp
  relock/io/tum.cpp
  relock/correction/drift_correction.cpp
  relock/correction/trajectory_refinement.cpp
  relock/eval/relations.cpp
  relock/eval/causal_bound.cpp
  relock/eval/statistics.cpp
  relock/eval/trajectory_metrics.cpp
  relock/eval/track_agreement.cpp
  relock/lidar/graph_slam.cpp
  relock/lidar/distance_transform.cpp
  relock/lidar/icp_matcher.cpp
  relock/lidar/icp_slam.cpp
  relock/lidar/likelihood_grid.cpp
  relock/lidar/scan_map_agreement.cpp
  relock/lidar/map_builder.cpp
  relock/lidar/map_options.cpp
  relock/lidar/rbpf_slam.cpp
  relock/pipeline/recording_health.cpp
  relock/pipeline/run.cpp
  relock/pipeline/run_options.cpp
  relock/pipeline/tracker_feed.cpp
  relock/report/heat_map.cpp
  relock/report/line_plot.cpp
  relock/report/map_canvas.cpp
  relock/report/tag_figures.cpp
  relock/rfid/fingerprint.cpp
  relock/rfid/global_start.cpp
  relock/rfid/holographic.cpp
  relock/rfid/isar_sar.cpp
  relock/rfid/phase_filter.cpp
  relock/rfid/phase_filter_track.cpp
  relock/rfid/phase_relock.cpp
  relock/rfid/multipath.cpp
  relock/rfid/pose_fit.cpp
  relock/rfid/reference_tags.cpp
  relock/rfid/segment_pose_estimator.cpp
  relock/rfid/tag_localization.cpp
  relock/rfid/tag_estimate.cpp
  relock/rfid/tag_reads.cpp
  relock/rfid/unwrap.cpp
  relock/rfid/window_smoother.cpp
  relock/sim/path.cpp
  relock/sim/rfid_channel.cpp
  relock/sim/scenario.cpp
  relock/sim/simulator.cpp
  relock/sim/world.cpp
  relock/tracking/filter_options.cpp
  relock/tracking/fusion_options.cpp
  relock/tracking/isar_tracker.cpp
  relock/tracking/odometry_tracker.cpp
  relock/tracking/particle_filter_tracker.cpp
  relock/tracking/rfid_tracker.cpp
  relock/tracking/sensor_model.cpp
)
add_library(relock::relock ALIAS relock)
target_include_directories(relock PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(relock
  PUBLIC relock_mrpt mrpt::maps mrpt::obs mrpt::config mrpt::io Eigen3::Eigen
  PRIVATE mrpt::slam mrpt::bayes mrpt::graphs NLopt::nlopt nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(relock SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS}
  $<TARGET_PROPERTY:mrpt::graphslam,INTERFACE_INCLUDE_DIRECTORIES>)
