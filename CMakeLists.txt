cmake_minimum_required(VERSION 3.25)
project(relativistic VERSION 0.1 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
# -O2 with frame pointers keeps profiles readable; never -ffast-math: the physics relies on IEEE
# semantics (exact zeros, no reassociation).
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG")

option(REL_WERROR "Treat warnings as errors" ON)
set(REL_WARNINGS -Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes)
if(REL_WERROR)
  list(APPEND REL_WARNINGS -Werror)
endif()

find_package(embree 3 REQUIRED)
find_package(OpenEXR 3 REQUIRED CONFIG)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(engine)
add_subdirectory(scenes)
add_subdirectory(bench)
add_subdirectory(blender_addon)

enable_testing()
add_subdirectory(tests)
