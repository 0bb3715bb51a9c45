# Tools for render farms (docs/farm.md): relativistic-merge, which merges renders of one frame
# split by samples, and relativistic-farm, which renders through Slurm.
add_executable(relativistic-merge merge/relativistic_merge.c)
target_compile_options(relativistic-merge PRIVATE ${REL_WARNINGS})
target_link_libraries(relativistic-merge PRIVATE OpenEXR::OpenEXRCore m)
set_target_properties(relativistic-merge PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
install(TARGETS relativistic-merge)

# The farm script names this build's launcher and merge tool (each may be overridden).
set(REL_FARM_LAUNCHER ${CMAKE_BINARY_DIR}/relativistic-blender)
set(REL_FARM_MERGE ${CMAKE_BINARY_DIR}/relativistic-merge)
configure_file(farm/relativistic-farm.in ${CMAKE_BINARY_DIR}/relativistic-farm @ONLY
               FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
                                WORLD_READ WORLD_EXECUTE)
