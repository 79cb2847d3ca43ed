find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(pomona_cli main.cpp synth.cpp analyze.cpp detect.cpp eval.cpp detector_args.cpp calibrate.cpp calibrate_arm.cpp config.cpp
  batch_outputs.cpp report.cpp)
set_target_properties(pomona_cli PROPERTIES OUTPUT_NAME pomona)
target_link_libraries(pomona_cli PRIVATE pomona::pomona CLI11::CLI11 nlohmann_json::nlohmann_json opencv_core opencv_calib3d opencv_imgproc opencv_imgcodecs)
install(TARGETS pomona_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
