# librelativistic, in layers (docs/architecture.md): physics, scene, backend and io at the bottom,
# then accel, shade, light, the render interface, the integrators, and the api. The objects are built
# once and linked both into the shared library (public symbols only) and into the white-box
# tests, which call internal functions such as the boosts directly.
add_library(relativistic_objects OBJECT
  src/accel/groups.c
  src/accel/seen_grid.c
  src/accel/spacetime.c
  src/accel/trace.c
  src/api/api.c
  src/backend/bvh.c
  src/backend/subdiv.cpp
  src/integrator/albedo.c
  src/integrator/common.c
  src/integrator/path.c
  src/io/image_io.c
  src/light/background.c
  src/light/distant.c
  src/light/emitters.c
  src/light/environment.c
  src/physics/colour.c
  src/physics/lorentz.c
  src/physics/spectrum.c
  src/render/camera.c
  src/render/filter.c
  src/render/render.c
  src/scene/context.c
  src/scene/light.c
  src/scene/program.c
  src/scene/scene.c
  src/shade/bsdf.c
  src/shade/material.c
  src/shade/noise.c
  src/shade/program.c
  src/shade/surface.c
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
