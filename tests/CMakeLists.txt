# C tests: one executable; every REL_TEST(suite, name) found in the sources is its own ctest case,
# labelled `fast` (ctest -L fast); the tests that run Blender are labelled `blender`.
set(REL_TEST_SOURCES
  c/test_main.c
  c/test_physics.c
  c/test_render.c
  c/test_api.c
  c/test_bsdf.c
  c/test_camera.c
  c/test_lights.c
  c/test_path.c
  c/test_spectrum.c
  c/test_doppler.c
  c/test_culling.c
  c/test_effects.c
  c/test_media.c
  c/test_stability.c
  c/test_nodes.c
  c/test_instances.c
  c/test_denoising.c
  c/test_worldlines.c
  c/test_adaptive.c
  c/render_util.c
)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/c/test_camera_framing.c)
  list(APPEND REL_TEST_SOURCES c/test_camera_framing.c)
endif()
add_executable(rel_tests ${REL_TEST_SOURCES})
target_link_libraries(rel_tests PRIVATE relativistic_objects scene_kit m)
target_include_directories(rel_tests PRIVATE ${PROJECT_SOURCE_DIR}/engine/src)
target_compile_options(rel_tests PRIVATE ${REL_WARNINGS} -Wno-missing-prototypes)

foreach(src ${REL_TEST_SOURCES})
  file(STRINGS ${src} lines REGEX "^REL_TEST\\(")
  foreach(line ${lines})
    string(REGEX REPLACE "^REL_TEST\\(([a-z_0-9]+), *([a-z_0-9]+)\\).*" "\\1.\\2" name "${line}")
    add_test(NAME ${name} COMMAND rel_tests ${name})
    set_tests_properties(${name} PROPERTIES LABELS fast)
  endforeach()
endforeach()

# The engine's layering, drawn from its includes (tools/check_layers.py, docs/architecture.md):
# no folder includes one above it, the folders have no circle, third-party headers stay in
# backend/ and io/; and the check itself finds each kind of fault planted in a copy.
find_program(REL_PYTHON3 python3 REQUIRED)
add_test(NAME layers.engine_includes_follow_the_layers
  COMMAND ${REL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/check_layers.py ${PROJECT_SOURCE_DIR}/engine/src)
add_test(NAME layers.check_finds_planted_faults
  COMMAND ${REL_PYTHON3} ${PROJECT_SOURCE_DIR}/tools/check_layers.py --self-test
          ${PROJECT_SOURCE_DIR}/engine/src)
set_tests_properties(layers.engine_includes_follow_the_layers layers.check_finds_planted_faults
  PROPERTIES LABELS fast)

# Camera framing against Blender itself: a headless Blender computes reference projections and
# renders Cycles images of the same cameras; the C tests compare the engine's camera with them.
find_program(BLENDER_EXECUTABLE blender REQUIRED)
set(REL_CAMERA_REFERENCE ${CMAKE_CURRENT_BINARY_DIR}/camera_framing)
add_test(NAME blender.camera_framing_reference
  COMMAND ${BLENDER_EXECUTABLE} -b --factory-startup --python-exit-code 1
          --python ${CMAKE_CURRENT_SOURCE_DIR}/blender/camera_framing.py -- ${REL_CAMERA_REFERENCE})
# (Blender's folder first on PATH, as the launcher does, so that Blender takes its own Python.)
get_filename_component(REL_BLENDER_DIR ${BLENDER_EXECUTABLE} DIRECTORY)
set_tests_properties(blender.camera_framing_reference PROPERTIES FIXTURES_SETUP camera_reference
  TIMEOUT 600 LABELS blender ENVIRONMENT "PATH=${REL_BLENDER_DIR}:$ENV{PATH}")
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/c/test_camera_framing.c)
set_tests_properties(camera.blender_projection camera.cycles_masks PROPERTIES
  FIXTURES_REQUIRED camera_reference LABELS blender ENVIRONMENT REL_CAMERA_REFERENCE=${REL_CAMERA_REFERENCE})
endif()

# Blender tests: every `def test_NAME` in tests/blender/test_SUITE.py runs as SUITE.NAME inside
# headless Blender through the launcher (addon.*, subdiv.*, path.*).
set(REL_LAUNCHER ${CMAKE_BINARY_DIR}/relativistic-blender)
# Every tests/blender/test_SUITE.py is a suite; each of its `def test_NAME` is the case SUITE.NAME.
file(GLOB REL_BLENDER_SUITES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_*.py)
foreach(script ${REL_BLENDER_SUITES})
  get_filename_component(suite ${script} NAME_WE)
  string(REGEX REPLACE "^test_" "" suite "${suite}")
  file(STRINGS ${script} suite_lines REGEX "^def test_")
  foreach(line ${suite_lines})
    string(REGEX REPLACE "^def test_([a-z_0-9]+)\\(.*" "\\1" name "${line}")
    add_test(NAME ${suite}.${name}
      COMMAND ${REL_LAUNCHER} -b --factory-startup --python-exit-code 1 --python ${script} -- ${name})
    set_tests_properties(${suite}.${name} PROPERTIES TIMEOUT 300 LABELS blender ENVIRONMENT
      "REL_LAUNCHER=${REL_LAUNCHER};REL_ADDON_ZIP=${CMAKE_BINARY_DIR}/relativistic-addon.zip")
    # A test that exits with 125 (harness.skip) does not apply to this Blender: skipped.
    set_tests_properties(${suite}.${name} PROPERTIES SKIP_RETURN_CODE 125)
  endforeach()
endforeach()

# The same Blender tests on the releases PyPI publishes as a Python module (`bpy`): every version
# of tests/bpy_versions.txt whose virtual environment ${CMAKE_BINARY_DIR}/bpy/VERSION exists when
# CMake configures (tools/install-bpy, `make bpy`; `make test` installs them first) gets a
# launcher bpy/relativistic-bpy-VERSION (tests/relativistic-bpy.in: Blender's command line
# through tests/bpy_cli.py, fresh user folders) and every SUITE.NAME again as
# blenderMAJOR.MINOR.SUITE.NAME (blender4.5.addon.registration_contract). The suite `install` is
# left out: it tests the application's launcher, `cmake --install` into the application's add-on
# folders and the preferences it saves on quit, none of which the module has.
set(REL_BPY_VERSIONS_FILE ${CMAKE_CURRENT_SOURCE_DIR}/bpy_versions.txt)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${REL_BPY_VERSIONS_FILE}
             ${CMAKE_CURRENT_SOURCE_DIR}/relativistic-bpy.in)
file(STRINGS ${REL_BPY_VERSIONS_FILE} REL_BPY_VERSIONS REGEX "^[0-9]")
set(REL_BPY_CLI ${CMAKE_CURRENT_SOURCE_DIR}/bpy_cli.py)
set(REL_ADDON_PARENT ${CMAKE_BINARY_DIR}/addon)
foreach(REL_BPY_VERSION ${REL_BPY_VERSIONS})
  string(STRIP "${REL_BPY_VERSION}" REL_BPY_VERSION)
  set(REL_BPY_VENV ${CMAKE_BINARY_DIR}/bpy/${REL_BPY_VERSION})
  if(NOT EXISTS ${REL_BPY_VENV}/bin/python)
    message(STATUS "bpy ${REL_BPY_VERSION}: not installed (tools/install-bpy), its tests are not registered")
    continue()
  endif()
  # One bridge for one Python ABI: a release whose Python has another would need its own build.
  execute_process(COMMAND ${REL_BPY_VENV}/bin/python -c
                          "import sysconfig; print(sysconfig.get_config_var('SOABI'))"
                  OUTPUT_VARIABLE bpy_soabi OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(REL_BRIDGE_SOABI AND NOT bpy_soabi STREQUAL REL_BRIDGE_SOABI)
    message(WARNING "bpy ${REL_BPY_VERSION}: its Python's ABI ${bpy_soabi} is not the bridge's "
                    "(${REL_BRIDGE_SOABI}); its tests are not registered")
    continue()
  endif()
  string(REGEX MATCH "^[0-9]+\\.[0-9]+" series "${REL_BPY_VERSION}")
  set(bpy_launcher ${CMAKE_BINARY_DIR}/bpy/relativistic-bpy-${REL_BPY_VERSION})
  configure_file(relativistic-bpy.in ${bpy_launcher} @ONLY
                 FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
                                  WORLD_READ WORLD_EXECUTE)
  foreach(script ${REL_BLENDER_SUITES})
    get_filename_component(suite ${script} NAME_WE)
    string(REGEX REPLACE "^test_" "" suite "${suite}")
    if(suite STREQUAL "install")
      continue()
    endif()
    file(STRINGS ${script} suite_lines REGEX "^def test_")
    foreach(line ${suite_lines})
      string(REGEX REPLACE "^def test_([a-z_0-9]+)\\(.*" "\\1" name "${line}")
      set(test blender${series}.${suite}.${name})
      add_test(NAME ${test}
        COMMAND ${bpy_launcher} -b --factory-startup --python-exit-code 1 --python ${script} -- ${name})
      set_tests_properties(${test} PROPERTIES TIMEOUT 300 LABELS "blender;bpy"
        SKIP_RETURN_CODE 125 ENVIRONMENT
        "REL_LAUNCHER=${bpy_launcher};REL_ADDON_ZIP=${CMAKE_BINARY_DIR}/relativistic-addon.zip;REL_BLENDER_SERIES=${series}")
    endforeach()
  endforeach()
endforeach()

# Render farm tests: every `def test_NAME` in tests/farm/test_farm.py runs as farm.NAME with the
# system Python, each on a single-node Slurm cluster of its own (skipped, exit 77, where one
# cannot start). One at a time: each cluster takes the machine's cores.
set(REL_FARM_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/farm/test_farm.py)
file(STRINGS ${REL_FARM_SCRIPT} farm_lines REGEX "^def test_")
foreach(line ${farm_lines})
  string(REGEX REPLACE "^def test_([a-z_0-9]+)\\(.*" "\\1" name "${line}")
  add_test(NAME farm.${name} COMMAND ${REL_PYTHON3} ${REL_FARM_SCRIPT} ${name})
  set_tests_properties(farm.${name} PROPERTIES TIMEOUT 600 LABELS "blender;farm"
    SKIP_RETURN_CODE 77 RESOURCE_LOCK slurm ENVIRONMENT "REL_BUILD=${CMAKE_BINARY_DIR}")
endforeach()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${REL_FARM_SCRIPT})

# GUI tests: every `def test_NAME` in tests/gui/test_*.py runs as gui.NAME in a real Blender
# window on a virtual X server (tests/gui/run_gui_test.sh, tests/gui/gui_harness.py); their
# screenshots go to tests/gui-shots/ in the build tree.
set(REL_GUI_SHOTS ${CMAKE_CURRENT_BINARY_DIR}/gui-shots)
file(GLOB REL_GUI_SCRIPTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gui/test_*.py)
foreach(script ${REL_GUI_SCRIPTS})
  file(STRINGS ${script} gui_lines REGEX "^def test_")
  foreach(line ${gui_lines})
    string(REGEX REPLACE "^def test_([a-z_0-9]+)\\(.*" "\\1" name "${line}")
    add_test(NAME gui.${name}
      COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/gui/run_gui_test.sh ${REL_LAUNCHER} ${script} ${name})
    set_tests_properties(gui.${name} PROPERTIES TIMEOUT 300 LABELS "blender;gui" ENVIRONMENT
      "REL_LAUNCHER=${REL_LAUNCHER};REL_GUI_SHOTS=${REL_GUI_SHOTS}")
  endforeach()
endforeach()
# Timed against a real key press: alone on the machine.
if(TEST gui.escape_stops_f12)
  set_tests_properties(gui.escape_stops_f12 PROPERTIES RUN_SERIAL TRUE)
endif()
