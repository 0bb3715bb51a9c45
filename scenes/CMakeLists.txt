add_library(scene_kit STATIC scene_kit.c)
# Only the public header: the executable that links scene_kit chooses the engine library.
target_include_directories(scene_kit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/engine/include)
target_link_libraries(scene_kit PUBLIC m)
target_compile_options(scene_kit PRIVATE ${REL_WARNINGS})

add_executable(checkered_cube checkered_cube.c)
target_link_libraries(checkered_cube PRIVATE scene_kit relativistic m)
target_compile_options(checkered_cube PRIVATE ${REL_WARNINGS})
