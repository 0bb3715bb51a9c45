# The two commands: `make demo` and `make test`. Each installs missing Debian packages (as root),
# configures, builds, then renders the demo or runs every test.
BUILD ?= build
JOBS ?= $(shell nproc)

.PHONY: all deps configure build demo test bench accuracy clean

all: build

deps:
	@sh tools/install-deps

# Warnings are errors under continuous integration (CI set in the environment), not for users.
WERROR ?= $(if $(CI),ON,OFF)

configure: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DREL_WERROR=$(WERROR) >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

DEMO_SCENE ?= cube_right_0.8c
LAUNCHER = $(BUILD)/relativistic-blender -b --factory-startup --python-exit-code 1

# Builds the demonstration .blend files into out/scenes, renders one of them as an animation
# through Blender and turns the frames into out/$(DEMO_SCENE).gif; also renders the engine-only
# stills (EXR with every pass, and PNG) of the checkered cube.
demo: build
	@mkdir -p out
	$(BUILD)/scenes/checkered_cube out
	$(LAUNCHER) --python scenes/build_scenes.py -- out/scenes
	rm -rf out/scenes/$(DEMO_SCENE)
	$(BUILD)/relativistic-blender -b out/scenes/$(DEMO_SCENE).blend -a
	ffmpeg -y -loglevel error -framerate 24 -i out/scenes/$(DEMO_SCENE)/frame_%04d.png \
	  -vf "split[a][b];[a]palettegen[p];[b][p]paletteuse" out/$(DEMO_SCENE).gif
	@echo "demo: out/$(DEMO_SCENE).gif, out/scenes/*.blend, out/cube_*.{exr,png}"

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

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
	rm -rf $(BUILD) out
