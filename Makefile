# The two commands: `make demo` and `make test`. Each installs missing Debian packages (as root),
# configures, builds, then renders the demo or runs every test (the Blender tests on Debian's
# Blender 3.4 and on the PyPI bpy modules of tests/bpy_versions.txt, which `make test` installs).
BUILD ?= build
JOBS ?= $(shell nproc)

.PHONY: all deps bpy configure build demo test sanitize bench accuracy clean

all: build

deps:
	@sh tools/install-deps

# Blender as a Python module from PyPI, each version of tests/bpy_versions.txt in a virtual
# environment of its own under $(BUILD)/bpy (about 350 MB each, downloaded once): the Blender tests
# also run on these releases. Only `make test` and `make bpy` need the network for it.
bpy: deps
	@sh tools/install-bpy $(BUILD)

# Warnings are errors under continuous integration (CI set in the environment), not for users.
WERROR ?= $(if $(CI),ON,OFF)

# With `make test`, configuring waits for the bpy modules, which it registers tests for.
configure: deps $(if $(filter test,$(MAKECMDGOALS)),bpy)
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DREL_WERROR=$(WERROR) >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

DEMO_SCENE ?= cube_right_0.8c
LAUNCHER = $(BUILD)/relativistic-blender -b --factory-startup --python-exit-code 1

# Builds the demonstration .blend files into out/scenes, renders one of them as an animation
# through Blender and turns the frames into out/$(DEMO_SCENE).gif; renders what an observer at
# 0.9c sees all around (an equirectangular still of panorama_0.9c, whose -a animation crosses the
# star field); also renders the engine-only stills (EXR with every pass, and PNG) of the
# checkered cube.
demo: build
	@mkdir -p out
	$(BUILD)/scenes/checkered_cube out
	$(LAUNCHER) --python scenes/build_scenes.py -- out/scenes
	rm -rf out/scenes/$(DEMO_SCENE)
	$(BUILD)/relativistic-blender -b out/scenes/$(DEMO_SCENE).blend -a
	ffmpeg -y -loglevel error -framerate 24 -i out/scenes/$(DEMO_SCENE)/frame_%04d.png \
	  -vf "split[a][b];[a]palettegen[p];[b][p]paletteuse" out/$(DEMO_SCENE).gif
	$(BUILD)/relativistic-blender -b out/scenes/panorama_0.9c.blend -o $(CURDIR)/out/panorama_0.9c_ -F PNG -f 48
	@echo "demo: out/$(DEMO_SCENE).gif, out/panorama_0.9c_0048.png, out/scenes/*.blend, out/cube_*.{exr,png}"

test: bpy build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# Sanitizers, each build in a directory of its own (never $(BUILD)): every fast C test under
# AddressSanitizer, LeakSanitizer and UndefinedBehaviorSanitizer, then the tests that render on
# several threads under ThreadSanitizer. A report ends the test that made it with a non-zero exit
# status, so it fails the test and the target. Warnings are left to the ordinary build.
SAN_BUILD ?= build-sanitize
TSAN_BUILD ?= build-tsan
ASAN_ENV = ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:detect_stack_use_after_return=1:strict_string_checks=1 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
# Embree and TBB are not built with TSan: tools/tsan.supp says what that makes it report.
TSAN_ENV = TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$(CURDIR)/tools/tsan.supp"
# Explicit 1 and 2 threads, progress and cancellation across threads, and renders on every core
# (the default) with each integrator, the culling and the spectral path.
TSAN_TESTS ?= ^(render[.](deterministic_and_grouped|progress_and_cancel|static_relativity_on_off|penrose_terrell_sphere)|path[.](furnace_closed_form|principle_of_relativity_spectral)|culling[.]albedo_identical|doppler[.]blackbody_temperature|adaptive[.](same_image_on_any_threads|continued_calls_make_the_single_render))$$

sanitize: deps
	@sh tools/install-sanitizer-deps
	@cmake -S . -B $(SAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DREL_WERROR=OFF \
	  -DREL_SANITIZE=address >/dev/null
	@cmake --build $(SAN_BUILD) -j $(JOBS)
	cd $(SAN_BUILD) && $(ASAN_ENV) ctest -L fast --no-tests=error --output-on-failure -j $(JOBS)
	@cmake -S . -B $(TSAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DREL_WERROR=OFF \
	  -DREL_SANITIZE=thread >/dev/null
	@cmake --build $(TSAN_BUILD) -j $(JOBS) --target rel_tests
	cd $(TSAN_BUILD) && $(TSAN_ENV) ctest -R '$(TSAN_TESTS)' --no-tests=error --output-on-failure -j $(JOBS)

bench: build
	sh tools/install-deps bench
	sh bench/run

# Regenerates docs/accuracy.md (and its plots) from measurements taken now: each accuracy knob's
# error against a converged reference, and its time.
accuracy: build
	sh tools/install-deps bench
	rm -rf $(BUILD)/accuracy
	$(LAUNCHER) --python bench/accuracy.py -- $(BUILD)/accuracy
	/usr/bin/python3 bench/accuracy_report.py $(BUILD)/accuracy docs \
	  "$$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $$(nproc) cores, Debian $$(cat /etc/debian_version)"

clean:
	rm -rf $(BUILD) $(SAN_BUILD) $(TSAN_BUILD) out
