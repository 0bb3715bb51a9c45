# The Blender add-on: the Python package, the C bridge built against Blender's Python (Debian's
# system Python 3.11), a copy of librelativistic beside it, the launcher and the add-on zip.
if(EXISTS /usr/bin/python3 AND NOT Python3_EXECUTABLE)
  # Blender runs Debian's system Python; build against its headers, not another on PATH.
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
# The Python ABI the bridge is built for (cpython-311-x86_64-linux-gnu): every Blender whose
# Python has it loads the same build (tests/CMakeLists.txt checks the bpy environments).
set(REL_BRIDGE_SOABI "${Python3_SOABI}" CACHE INTERNAL "The bridge's Python ABI")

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

# The same package as an extension for Blender 4.2 and later (Get Extensions > Install from
# Disk, or bpy.ops.extensions.package_install_files): blender_manifest.toml at the zip's root,
# beside the package's files (no folder of its own, no __pycache__).
set(REL_EXTENSION_ZIP ${CMAKE_BINARY_DIR}/relativistic-extension.zip)
set(REL_EXTENSION_STAGE ${CMAKE_CURRENT_BINARY_DIR}/extension)
set(REL_EXTENSION_SCRIPT ${CMAKE_CURRENT_BINARY_DIR}/pack_extension.cmake)
file(CONFIGURE OUTPUT ${REL_EXTENSION_SCRIPT} @ONLY CONTENT [=[
# Generated from blender_addon/CMakeLists.txt; packs relativistic-extension.zip.
file(REMOVE_RECURSE "@REL_EXTENSION_STAGE@")
file(COPY "@REL_ADDON_DIR@/" DESTINATION "@REL_EXTENSION_STAGE@" PATTERN __pycache__ EXCLUDE)
file(COPY "@CMAKE_CURRENT_SOURCE_DIR@/blender_manifest.toml" DESTINATION "@REL_EXTENSION_STAGE@")
file(GLOB_RECURSE files LIST_DIRECTORIES OFF RELATIVE "@REL_EXTENSION_STAGE@" "@REL_EXTENSION_STAGE@/*")
list(SORT files)
file(REMOVE "@REL_EXTENSION_ZIP@")
execute_process(COMMAND "@CMAKE_COMMAND@" -E tar cf "@REL_EXTENSION_ZIP@" --format=zip ${files}
                WORKING_DIRECTORY "@REL_EXTENSION_STAGE@" COMMAND_ERROR_IS_FATAL ANY)
]=])
add_custom_command(OUTPUT ${REL_EXTENSION_ZIP}
  COMMAND ${CMAKE_COMMAND} -P ${REL_EXTENSION_SCRIPT}
  DEPENDS relativistic_bridge ${py_outputs} ${CMAKE_CURRENT_SOURCE_DIR}/blender_manifest.toml
          ${REL_EXTENSION_SCRIPT}
  COMMENT "Packing relativistic-extension.zip")
add_custom_target(relativistic_extension_zip ALL DEPENDS ${REL_EXTENSION_ZIP})

# Installing (README.md, "Installing"). Where the add-on goes is decided when `cmake --install`
# runs, so that BLENDER_USER_SCRIPTS, HOME, --prefix and DESTDIR of that moment count:
# - REL_BLENDER_ADDONS_DIR set: there (a relative path is under the install prefix);
# - otherwise, with CMake's default prefix (/usr/local): Blender's user add-ons folder,
#   $BLENDER_USER_SCRIPTS/addons, or ~/.config/blender/<series>/scripts/addons without it;
# - otherwise (--prefix P, or CMAKE_INSTALL_PREFIX=P at configure time):
#   P/share/blender/scripts/addons, the layout of Debian's system add-ons folder.
# With a prefix other than the default, a launcher that enables the installed add-on also goes
# into P/bin. DESTDIR is put in front of every absolute destination by file(INSTALL).
include(GNUInstallDirs)
# A build tree configured before this rule existed caches the old configure-time default.
get_property(rel_addons_help CACHE REL_BLENDER_ADDONS_DIR PROPERTY HELPSTRING)
if(rel_addons_help STREQUAL "Where `cmake --install` puts the add-on"
   AND REL_BLENDER_ADDONS_DIR STREQUAL "$ENV{HOME}/.config/blender/3.4/scripts/addons")
  unset(REL_BLENDER_ADDONS_DIR CACHE)
endif()
# A STRING, not a PATH: CMake would turn a relative -D value into one under the current folder.
set(REL_BLENDER_ADDONS_DIR "" CACHE STRING
    "Where `cmake --install` puts the add-on folder; relative: under the install prefix; empty: decided at install time (README.md, Installing)")
# The Blender release whose user folder (~/.config/blender/<series>) receives the add-on.
set(REL_BLENDER_SERIES 3.4)
set(REL_INSTALL_SCRIPT ${CMAKE_CURRENT_BINARY_DIR}/install_addon.cmake)
file(CONFIGURE OUTPUT ${REL_INSTALL_SCRIPT} @ONLY CONTENT [=[
# Generated from blender_addon/CMakeLists.txt; run by `cmake --install`.
set(addons_dir "@REL_BLENDER_ADDONS_DIR@")
# The launcher must name absolute folders: a relative --prefix is taken from the current folder.
cmake_path(ABSOLUTE_PATH CMAKE_INSTALL_PREFIX BASE_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}" NORMALIZE
           OUTPUT_VARIABLE prefix)
string(REGEX REPLACE "(.)/+$" "\\1" prefix "${prefix}")
set(default_prefix OFF)
if(prefix STREQUAL "/usr/local")
  set(default_prefix ON)
endif()
if(NOT addons_dir STREQUAL "")
  if(NOT IS_ABSOLUTE "${addons_dir}")
    set(addons_dir "${prefix}/${addons_dir}")
  endif()
elseif(NOT default_prefix)
  set(addons_dir "${prefix}/@CMAKE_INSTALL_DATADIR@/blender/scripts/addons")
elseif(NOT "$ENV{BLENDER_USER_SCRIPTS}" STREQUAL "")
  set(addons_dir "$ENV{BLENDER_USER_SCRIPTS}/addons")
elseif(NOT "$ENV{HOME}" STREQUAL "")
  set(addons_dir "$ENV{HOME}/.config/blender/@REL_BLENDER_SERIES@/scripts/addons")
else()
  message(FATAL_ERROR "Neither BLENDER_USER_SCRIPTS nor HOME is set: set REL_BLENDER_ADDONS_DIR")
endif()
file(INSTALL "@REL_ADDON_DIR@" DESTINATION "${addons_dir}" USE_SOURCE_PERMISSIONS
     PATTERN __pycache__ EXCLUDE)
if(NOT default_prefix)
  # The installed launcher names the final add-on folder, without DESTDIR.
  set(BLENDER_EXECUTABLE "@BLENDER_EXECUTABLE@")
  set(REL_ADDON_PARENT "${addons_dir}")
  configure_file("@CMAKE_CURRENT_SOURCE_DIR@/relativistic-blender.in"
                 "@CMAKE_CURRENT_BINARY_DIR@/installed/relativistic-blender" @ONLY)
  file(INSTALL "@CMAKE_CURRENT_BINARY_DIR@/installed/relativistic-blender"
       DESTINATION "${prefix}/@CMAKE_INSTALL_BINDIR@"
       FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
                        WORLD_READ WORLD_EXECUTE)
endif()
]=])
install(SCRIPT ${REL_INSTALL_SCRIPT})
