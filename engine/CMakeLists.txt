# librelativistic: the physics, scene, backend, render and api modules. The objects are built
# once and linked both into the shared library (public symbols only) and into the white-box
# tests, which call internal functions such as the boosts directly.
add_library(relativistic_objects OBJECT
  src/api/api.c
  src/api/context.c
  src/backend/bvh.c
  src/backend/image_io.c
  src/backend/subdiv.cpp
  src/physics/lorentz.c
  src/physics/spectrum.c
  src/render/camera.c
  src/render/colour.c
  src/render/filter.c
  src/render/integrator_albedo.c
  src/render/integrator_path.c
  src/render/lights.c
  src/render/shading.c
  src/render/spacetime.c
  src/render/seen_grid.c
  src/render/render.c
  src/render/trace.c
  src/scene/scene.c
)
# Link-time optimisation lets the small physics functions inline into the tracer's per-group
# loop across translation units.
set_target_properties(relativistic_objects PROPERTIES POSITION_INDEPENDENT_CODE ON
                      C_VISIBILITY_PRESET hidden INTERPROCEDURAL_OPTIMIZATION ON)
target_include_directories(relativistic_objects PUBLIC include)
target_compile_definitions(relativistic_objects PRIVATE REL_BUILDING_LIBRARY)
target_compile_options(relativistic_objects PRIVATE ${REL_WARNINGS})
target_link_libraries(relativistic_objects PUBLIC embree OpenEXR::OpenEXRCore PNG::PNG
                      rel_opensubdiv Threads::Threads m)

add_library(relativistic SHARED $<TARGET_OBJECTS:relativistic_objects>)
target_include_directories(relativistic PUBLIC include)
target_link_libraries(relativistic PRIVATE embree OpenEXR::OpenEXRCore PNG::PNG rel_opensubdiv
                      Threads::Threads m)
set_target_properties(relativistic PROPERTIES VERSION 0.1 SOVERSION 0
                      INTERPROCEDURAL_OPTIMIZATION ON)
