add_executable(bench_localize bench_localize.cpp)
target_compile_options(bench_localize PRIVATE -Wall -Wextra)
target_link_libraries(bench_localize PRIVATE pomona::pomona)
