cmake_minimum_required(VERSION 3.16)
# C is needed too: PCL's config pulls VTK, whose MPI component wants MPI::MPI_C.
project(pomona VERSION 0.1.0 LANGUAGES C CXX)

option(POMONA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(POMONA_BUILD_APPS "Build the pomona command-line program" ON)
option(POMONA_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(POMONA_BUILD_EXAMPLES "Build examples/ (the controller example)" ON)
option(POMONA_BUILD_PYTHON "Build the Python module (pybind11) into build/python" ON)
option(POMONA_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(POMONA_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (clang; implies POMONA_SANITIZE)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# Compiler flags, once for every target.
add_compile_options(-Wall -Wextra)
if(POMONA_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "POMONA_BUILD_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  set(POMONA_SANITIZE ON)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(POMONA_SANITIZE)
  # Every UBSan finding is fatal (a test or fuzz run fails), not a line in a log.
  set(POMONA_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_compile_options(${POMONA_SANITIZER_FLAGS})
  add_link_options(${POMONA_SANITIZER_FLAGS})
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d dnn aruco)
find_package(PCL 1.10 REQUIRED COMPONENTS common io sample_consensus segmentation kdtree features filters search)
find_package(Ceres 2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(octomap REQUIRED)

add_subdirectory(src)

if(POMONA_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(POMONA_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(POMONA_BUILD_PYTHON AND NOT POMONA_SANITIZE)
  # (Not under the sanitizers: a Python interpreter cannot load an ASan-built module.)
  # Debian's interpreter, whose numpy and pytest the packages install, unless told otherwise
  # (a pyenv or venv python3 earlier on PATH has neither).
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
  add_subdirectory(python)
endif()
if(POMONA_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(POMONA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(POMONA_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

# ---- install + export so that find_package(pomona) works -------------------
install(DIRECTORY include/pomona DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY calib/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pomona/calib)
install(DIRECTORY data/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/pomona/models FILES_MATCHING PATTERN "*.onnx" PATTERN "*.json" PATTERN "*.md")
install(EXPORT pomonaTargets NAMESPACE pomona::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pomona)
configure_package_config_file(cmake/pomonaConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pomonaConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pomona)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pomonaConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pomonaConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/pomonaConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pomona)
