# The Blender add-on: the Python package, the C bridge built against Blender's Python (Debian's
# system Python 3.11), a copy of librelativistic beside it, the launcher and the add-on zip.
if(EXISTS /usr/bin/python3 AND NOT Python3_EXECUTABLE)
  # Blender runs Debian's system Python; build against its headers, not another on PATH.
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter Development.Module)

set(REL_ADDON_PARENT ${CMAKE_BINARY_DIR}/addon)
set(REL_ADDON_DIR ${REL_ADDON_PARENT}/relativistic)
# Every Python module of the add-on package (a new module needs no edit here).
file(GLOB_RECURSE REL_ADDON_PY CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/relativistic
     ${CMAKE_CURRENT_SOURCE_DIR}/relativistic/*.py)

Python3_add_library(relativistic_bridge MODULE bridge/bridge.c)
target_link_libraries(relativistic_bridge PRIVATE relativistic)
target_compile_options(relativistic_bridge PRIVATE ${REL_WARNINGS} -Wno-missing-field-initializers
                       -Wno-cast-function-type)
# $ORIGIN: the bridge finds librelativistic beside itself, in the build tree and wherever the
# add-on is installed.
set_target_properties(relativistic_bridge PROPERTIES
  OUTPUT_NAME _bridge PREFIX "" SUFFIX ".so"
  LIBRARY_OUTPUT_DIRECTORY ${REL_ADDON_DIR}
  BUILD_RPATH "$ORIGIN" INSTALL_RPATH "$ORIGIN" BUILD_WITH_INSTALL_RPATH ON)
add_custom_command(TARGET relativistic_bridge POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:relativistic>
          ${REL_ADDON_DIR}/$<TARGET_SONAME_FILE_NAME:relativistic>
  COMMENT "Placing librelativistic beside the bridge")

set(py_outputs "")
foreach(f ${REL_ADDON_PY})
  add_custom_command(OUTPUT ${REL_ADDON_DIR}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/relativistic/${f} ${REL_ADDON_DIR}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/relativistic/${f})
  list(APPEND py_outputs ${REL_ADDON_DIR}/${f})
endforeach()
add_custom_target(relativistic_addon_py ALL DEPENDS ${py_outputs})

find_program(BLENDER_EXECUTABLE blender REQUIRED)
configure_file(relativistic-blender.in ${CMAKE_BINARY_DIR}/relativistic-blender @ONLY
               FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
                                WORLD_READ WORLD_EXECUTE)

# An installable zip for Edit > Preferences > Add-ons > Install.
add_custom_target(relativistic_addon_zip ALL
  COMMAND ${CMAKE_COMMAND} -E tar cf ${CMAKE_BINARY_DIR}/relativistic-addon.zip --format=zip
          relativistic
  WORKING_DIRECTORY ${REL_ADDON_PARENT}
  DEPENDS relativistic_bridge relativistic_addon_py
  COMMENT "Packing relativistic-addon.zip")

# `cmake --install build` copies the add-on into the user's Blender add-ons folder.
set(REL_BLENDER_ADDONS_DIR "$ENV{HOME}/.config/blender/3.4/scripts/addons" CACHE PATH
    "Where `cmake --install` puts the add-on")
install(DIRECTORY ${REL_ADDON_DIR} DESTINATION ${REL_BLENDER_ADDONS_DIR}
        USE_SOURCE_PERMISSIONS)
