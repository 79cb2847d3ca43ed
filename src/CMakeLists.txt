add_library(pomona SHARED
  types.cpp
  pose.cpp
  geometry.cpp
  depth_noise.cpp
  io/rgbd_frame.cpp
  io/image_file.cpp
  io/pcd.cpp
  io/pcl_adapter.cpp
  io/json.cpp
  io/calib_io.cpp
  io/yaml_file.cpp
  util/input_file.cpp
  io/input_limits.cpp
  io/safe_output.cpp
  io/frame_input.cpp
  io/pipeline_config_yaml.cpp
  io/arm_io.cpp
  io/fruits_csv.cpp
  io/batch_inputs.cpp
  io/yolo_labels.cpp
  io/board_yaml.cpp
  io/scene_dir.cpp
  io/calib_set_dir.cpp
  io/board_images.cpp
  io/obstacle_map_file.cpp
  io/ply_mesh.cpp
  report/annotate.cpp
  report/html_report.cpp
  report/ply_export.cpp
  cloud/organized_cloud.cpp
  cloud/lift.cpp
  cloud/fruit_colour.cpp
  cloud/box_looseness.cpp
  cloud/noise_estimate.cpp
  cloud3d/find_apples.cpp
  fit/sphere_fit.cpp
  fit/spheroid_fit.cpp
  fit/sphere_checks.cpp
  fit/baselines.cpp
  fit/pcl_ransac_sphere.cpp
  detect/detector.cpp
  detect/nms.cpp
  detect/yolo_decode.cpp
  detect/metrics.cpp
  detect/onnx_yolo.cpp
  detect/onnx_model_check.cpp
  detect/colour_detector.cpp
  detect/detector_config.cpp
  detect/tiling.cpp
  calib/board.cpp
  calib/hand_eye.cpp
  calib/view_noise.cpp
  calib/hand_eye_diagnosis.cpp
  calib/hand_eye_planning.cpp
  calib/hand_eye_check.cpp
  calib/camera_calibration.cpp
  cluster/kdtree.cpp
  cluster/dbscan.cpp
  map/obstacle_map.cpp
  plan/approach.cpp
  plan/pick_planner.cpp
  plan/cartesian_arm.cpp
  localize.cpp
  size_prior.cpp
  box_alignment.cpp
  harvest.cpp
  fusion/fruit_tracker.cpp
  pipeline_config.cpp
  pipeline.cpp
  sim/camera_model.cpp
  sim/scene.cpp
  sim/render.cpp
  sim/calib_set.cpp
  sim/multi_view.cpp
  sim/merged_cloud.cpp
)
if(POMONA_BUILD_FUZZ)
  # The numeric stages compare computed values (loop indices, residuals, depths), not input
  # bytes, so libFuzzer's comparison tracing finds nothing a byte mutation can use there; it
  # cost 40 % of fuzz_pipeline's time (perf). Edge coverage stays on; the readers keep tracing.
  set_source_files_properties(cloud/organized_cloud.cpp cloud/lift.cpp cloud/fruit_colour.cpp cloud/box_looseness.cpp cloud/noise_estimate.cpp
    fit/sphere_fit.cpp fit/sphere_checks.cpp cluster/kdtree.cpp cluster/dbscan.cpp map/obstacle_map.cpp
    plan/approach.cpp plan/pick_planner.cpp localize.cpp size_prior.cpp box_alignment.cpp harvest.cpp geometry.cpp depth_noise.cpp types.cpp
    PROPERTIES COMPILE_OPTIONS -fno-sanitize-coverage=trace-cmp)
endif()
add_library(pomona::pomona ALIAS pomona)
set_target_properties(pomona PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                                        EXPORT_NAME pomona)
target_compile_features(pomona PUBLIC cxx_std_17)
target_include_directories(pomona
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PCL_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(pomona
  PUBLIC Eigen3::Eigen
  PRIVATE ${OpenCV_LIBS} ${PCL_LIBRARIES} Ceres::ceres nlohmann_json::nlohmann_json ${OCTOMAP_LIBRARIES})
target_compile_definitions(pomona PRIVATE ${PCL_DEFINITIONS}
  POMONA_SOURCE_MODEL_DIR="${PROJECT_SOURCE_DIR}/data/models"
  POMONA_INSTALL_MODEL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/pomona/models")

install(TARGETS pomona EXPORT pomonaTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
