# The Python module `pomona`, built into build/python (PYTHONPATH=build/python) and installed
# into lib/python3/dist-packages under the prefix.
find_package(pybind11 CONFIG REQUIRED)
# NO_EXTRAS: no LTO (its serial-compilation notice would be the build's only warning).
pybind11_add_module(pomona_python NO_EXTRAS pomona_module.cpp)
set_target_properties(pomona_python PROPERTIES OUTPUT_NAME pomona
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python
  INSTALL_RPATH "$ORIGIN/../..")
target_link_libraries(pomona_python PRIVATE pomona::pomona)
install(TARGETS pomona_python LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages)
