add_executable(bench_primary bench_primary.c)
target_link_libraries(bench_primary PRIVATE scene_kit relativistic m)
target_compile_options(bench_primary PRIVATE ${REL_WARNINGS})
