# waterlight: make deps | all | run | test | bench | sanitize | clean
# Every host/*.c goes into the library that the renderer, the tests and the bench link;
# host/cli/*.c (main and the subcommands) only into the waterlight binary. Each
# tests/test_*.c is one cmocka binary.

CC      ?= cc
CXX     ?= g++
BUILD   := build
KDIR    := $(abspath kernels)
PKGS    := OpenCL clFFT OpenImageIO cmocka libcjson assimp
DEB_PKGS := pkg-config g++ pocl-opencl-icd ocl-icd-opencl-dev opencl-headers libclfft-dev \
            libopenimageio-dev libcmocka-dev libcjson-dev libassimp-dev \
            python3-numpy python3-matplotlib python3-distributed
# (the python3-* packages are for tools/sweep.py, run by Debian's /usr/bin/python3 and
#  tests/test_sweep.c)
BENCH_DEB_PKGS := libembree-dev libfftw3-dev libllvm19 python3-venv
MITSUBA_VERSION := 3.9.1
MITSUBA_VENV := $(BUILD)/mitsuba-venv
MITSUBA_STAMP := $(MITSUBA_VENV)/.mitsuba-$(MITSUBA_VERSION)
MITSUBA ?= 1
export DRJIT_LIBLLVM_PATH ?= /usr/lib/$(shell gcc -print-multiarch 2>/dev/null)/libLLVM.so.19.1
FUZZ_DEB_PKGS := clang libclang-rt-14-dev
VALGRIND_DEB_PKGS := valgrind

PKG_CFLAGS = $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
PKG_LIBS   = $(shell pkg-config --libs $(PKGS) 2>/dev/null)
CPPFLAGS += -DCL_TARGET_OPENCL_VERSION=120 -DWL_KERNEL_DIR='"$(KDIR)"' -iquote host -iquote kernels
OPT      ?= -O2 -g
SAN      ?=
WARN     := -Wall -Wextra -Werror
CFLAGS   += -std=c11 $(WARN) $(OPT) $(SAN) $(PKG_CFLAGS)
CXXFLAGS += -std=c++17 $(WARN) $(OPT) $(SAN) $(PKG_CFLAGS)
LDLIBS   += $(PKG_LIBS) -lstdc++ -lm -lpthread $(SAN)

LIB_C   := $(wildcard host/*.c)
CLI_OBJ := $(patsubst %.c,$(BUILD)/%.o,$(wildcard host/cli/*.c))
LIB_CXX := $(wildcard host/*.cpp)
LIB_OBJ := $(LIB_C:%.c=$(BUILD)/%.o) $(LIB_CXX:%.cpp=$(BUILD)/%.o)
TEST_SRC := $(wildcard tests/test_*.c)
TEST_AUX := $(filter-out $(TEST_SRC),$(wildcard tests/*.c))
TEST_BIN := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
# long statistical runs and campaigns (minutes each): make check-long, run by .ci/run too
LONG_SRC := $(wildcard tests/long/test_*.c)
LONG_BIN := $(LONG_SRC:tests/%.c=$(BUILD)/tests/%)
HDRS := $(wildcard host/*.h host/cli/*.h kernels/shared/*.h tests/*.h)

export POCL_CACHE_DIR ?= $(abspath $(BUILD)/pocl-cache)
export WL_KERNEL_DIR ?= $(KDIR)
export WL_BIN := $(abspath $(BUILD)/waterlight)

.PHONY: all deps deps-bench deps-fuzz run test unit check-long bench sanitize valgrind fuzz fuzz-ci fuzz-campaign clean
all: $(BUILD)/waterlight

deps:
	@bash tools/deps.sh $(DEB_PKGS)

deps-bench: $(if $(filter 0,$(MITSUBA)),,$(MITSUBA_STAMP))
	@bash tools/deps.sh $(DEB_PKGS) $(BENCH_DEB_PKGS)

# The Mitsuba 3 peer of make bench (tools/bench_mitsuba.py): from PyPI into a venv of Debian's
# python3; Dr.Jit's LLVM backend needs LLVM >= 15 and Debian's libLLVM-15 cannot select the
# llvm.minimum that Dr.Jit 1.5 emits ("Cannot select: fminimum"), hence bookworm's libllvm19.
$(MITSUBA_STAMP):
	@bash tools/deps.sh $(DEB_PKGS) $(BENCH_DEB_PKGS)
	rm -rf $(MITSUBA_VENV)
	/usr/bin/python3 -m venv $(MITSUBA_VENV)
	$(MITSUBA_VENV)/bin/pip install -q mitsuba==$(MITSUBA_VERSION) numpy
	@touch $@

$(BUILD)/%.o: %.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/%.o: %.cpp $(HDRS)
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@

$(BUILD)/waterlight: $(CLI_OBJ) $(LIB_OBJ)
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)

$(BUILD)/tests/%: tests/%.c $(TEST_AUX) $(LIB_OBJ) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -Itests -o $@ $< $(TEST_AUX) $(LIB_OBJ) $(LDLIBS)

# these run the binary (WL_BIN) as well
$(BUILD)/tests/test_cli $(BUILD)/tests/test_ocean $(BUILD)/tests/test_gltf_render \
  $(BUILD)/tests/test_ocean_export: | $(BUILD)/waterlight

# The default picture: the thesis pool with its photon maps (pm, 16 spp), which beats the
# scene's own 100-spp path tracing by ~30x in relMSE in no more time (docs/scenes.md, "The
# default picture"); waterlight prints where the images went and the seconds it took.
RUN_SETS := --set integrator.type=pm --set film.spp=16
run: deps all
	@mkdir -p out
	$(BUILD)/waterlight render scenes/pool.json $(RUN_SETS) -o out/pool.exr -o out/pool.png

# Unit and kernel tests; cmocka prints a summary per binary, tools/run-tests.sh totals them.
test: deps $(TEST_BIN) $(BUILD)/waterlight
	@bash tools/run-tests.sh $(TEST_BIN)

unit: $(TEST_BIN) $(BUILD)/waterlight
	@bash tools/run-tests.sh $(TEST_BIN)

# The long tests (tests/long/): the statistical checks too slow for make test.
check-long: deps $(LONG_BIN) $(BUILD)/waterlight
	@bash tools/run-tests.sh $(LONG_BIN)

# make bench prints one table, then the Mitsuba comparison's (tools/bench_mitsuba.py: the
# pool in both renderers, pt against Mitsuba's path, interleaved; minutes, and the first run
# renders its reference, cached under build/bench-mitsuba/). BENCH_ARGS passes options to
# wl_bench, MITSUBA_ARGS to bench_mitsuba.py, e.g.
#   make bench BENCH_ARGS=--json=out/bench.json     (the same rows as JSON too)
#   make bench BENCH_ARGS="--only trace,ocean --runs 9"   (wl_bench --help lists them)
#   make bench MITSUBA_ARGS=--quick     (125x125, 4 spp, 2 pairs)
#   make bench MITSUBA=0                (no Mitsuba: neither installed nor run)
BENCH_SRC := $(wildcard tools/bench*.c)
BENCH_ARGS ?=
MITSUBA_ARGS ?=
$(BUILD)/wl_bench: $(BENCH_SRC) tools/bench.h $(LIB_OBJ) $(HDRS)
	$(CC) $(CPPFLAGS) -DWL_BENCH_FFTW $(CFLAGS) -o $@ $(BENCH_SRC) $(LIB_OBJ) $(LDLIBS) \
	  -lembree3 -lfftw3f -lfftw3f_threads

# tools/anim_metrics.c: relMSE, flicker and identical-frame counts of rendered frames
# (docs/performance.md, "Animation"; tools/anim_measure.sh runs it)
$(BUILD)/anim_metrics: tools/anim_metrics.c $(LIB_OBJ) $(HDRS)
	$(CC) $(CPPFLAGS) $(CFLAGS) -o $@ tools/anim_metrics.c $(LIB_OBJ) $(LDLIBS)

bench: deps-bench all $(BUILD)/wl_bench
	@mkdir -p out
	$(BUILD)/wl_bench $(BENCH_ARGS)
ifneq ($(MITSUBA),0)
	$(MITSUBA_VENV)/bin/python tools/bench_mitsuba.py $(MITSUBA_ARGS)
endif

# Host code with AddressSanitizer + UBSan, running the unit tests.
# LeakSanitizer: leaks inside PoCL's LLVM JIT and clFFT's plan cache are theirs, not ours
# (tests/lsan.supp lists them by library); everything else still fails the run.
# new_delete_type_mismatch=0: clFFT 2.12's clfftDestroyPlan deletes a plan through the wrong
# type (FFTRepo::deletePlan); our code is C apart from the OIIO shim.
sanitize: deps
	ASAN_OPTIONS=new_delete_type_mismatch=0 \
	LSAN_OPTIONS=suppressions=$(abspath tests/lsan.supp):print_suppressions=0 \
	$(MAKE) BUILD=$(BUILD)/san OPT="-O1 -g" \
	  SAN="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" unit

# A small render (the pool, pt and pm) under valgrind: any invalid access, use of an
# uninitialised value or definite leak outside PoCL/LLVM (tests/valgrind.supp) fails.
VALGRIND := valgrind --error-exitcode=3 --leak-check=full --errors-for-leak-kinds=definite \
            --show-leak-kinds=definite --suppressions=$(abspath tests/valgrind.supp)
VG_PT := scenes/tiny_pool.json --set film.width=8 --set film.height=8 --set film.spp=1 \
         -o $(BUILD)/test-tmp/vg.exr --quiet
VG_PM := $(VG_PT) --set integrator.type=pm --set integrator.global_photons=2000 \
         --set integrator.caustic_photons=5000
# each render runs once natively first, so PoCL's kernel cache is warm (a cold JIT under
# valgrind takes many minutes)
valgrind: deps all
	@bash tools/deps.sh $(VALGRIND_DEB_PKGS)
	@mkdir -p $(BUILD)/test-tmp
	$(BUILD)/waterlight render $(VG_PT) && $(VALGRIND) $(BUILD)/waterlight render $(VG_PT)
	$(BUILD)/waterlight render $(VG_PM) && $(VALGRIND) $(BUILD)/waterlight render $(VG_PM)

# Fuzzing (libFuzzer, clang): the scene parser and the Assimp mesh path (docs/fuzzing.md).
# Each harness is built twice:
#   build/fuzz/fuzz_*       with the loader's own limits: fuzz-ci and the leak pass run these
#   build/fuzz/fast/fuzz_*  with FUZZ_LIMITS (the same checks refuse a scene of more than 16384
#                           vertices or 32768 triangles sooner): the campaign runs these
# make fuzz: both fast harnesses at once for FUZZ_SECONDS, one process each, at the lowest CPU
# priority (tests/fuzz/idle.sh); the mesh harness with ASan's fast unwinder and without leak
# checks (FUZZ_MESH_ENV), then the leak pass: the full mesh build (full unwinding, so Assimp's
# own leaks can be suppressed) runs every input of the mesh corpus once. A finding stops its
# harness and is saved to build/fuzz/artifacts/; any artifact fails the target. Logs go to
# build/fuzz/logs/.
# fuzz-ci: a short scene-parser pass plus every saved regression input (tests/fuzz/regressions/:
# scene_* for the scene harness, mesh_* for the mesh one). Both builds stop at the first UBSan
# report (-fno-sanitize-recover), so undefined behaviour is a finding, not a line in the log
# (the mesh_*_assimp_hang.bin inputs loop Assimp 5.2's PLY parser forever: mesh_import.c's PLY
# header pre-check refuses them first, and -timeout=10 turns a regression into a failure).
FUZZ_SECONDS ?= 60
FUZZ_NICE ?= tests/fuzz/idle.sh
FUZZ_CFLAGS := -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
               -iquote host -iquote kernels \
               -DCL_TARGET_OPENCL_VERSION=120
FUZZ_LIMITS := -DWL_SCENE_MAX_VERTS=16384 -DWL_SCENE_MAX_TRIS=32768
# -timeout counts wall time, and a starved idle-priority input took up to 80x its CPU time here
FUZZ_OPTS := -timeout=60 -rss_limit_mb=4096
FUZZ_CAMPAIGN_OPTS := $(FUZZ_OPTS) -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 \
                      -artifact_prefix=$(BUILD)/fuzz/artifacts/
FUZZ_MESH_ENV := ASAN_OPTIONS=fast_unwind_on_malloc=1:detect_leaks=0
FUZZ_SRC := host/scene.c host/scene_read.c host/scene_set.c host/scene_materials.c \
            host/scene_geom.c host/shapes.c host/mesh_import.c host/scene_gltf.c host/scene_ocean.c \
            host/gltf_check.c host/gltf_check_refs.c host/gltf_ocean.c \
            host/lights.c host/scene_sky.c host/sky.c host/solar.c host/foam.c host/ocean_slope.c \
            host/ocean.c host/cl_util.c host/media.c host/wl_log.c
$(BUILD)/fuzz/fuzz_%: tests/fuzz/fuzz_%.c $(FUZZ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	clang $(FUZZ_CFLAGS) $(PKG_CFLAGS) -o $@ $< $(FUZZ_SRC) $(PKG_LIBS) -lm

$(BUILD)/fuzz/fast/fuzz_%: tests/fuzz/fuzz_%.c $(FUZZ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	clang $(FUZZ_CFLAGS) $(FUZZ_LIMITS) $(PKG_CFLAGS) -o $@ $< $(FUZZ_SRC) $(PKG_LIBS) -lm

# build/fuzz/nosan/fuzz_*: FUZZ_LIMITS, libFuzzer + UBSan, no ASan: make fuzz-campaign fuzzes with
# these for volume (no shadow memory, glibc's malloc), then replays every corpus input and
# artifact through the full ASan+UBSan builds above (docs/fuzzing.md, "Builds").
FUZZ_COMMA := ,
FUZZ_NOSAN_CFLAGS := $(subst -fsanitize=fuzzer$(FUZZ_COMMA)address,-fsanitize=fuzzer,$(FUZZ_CFLAGS))
$(BUILD)/fuzz/nosan/fuzz_%: tests/fuzz/fuzz_%.c $(FUZZ_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	clang $(FUZZ_NOSAN_CFLAGS) $(FUZZ_LIMITS) $(PKG_CFLAGS) -o $@ $< $(FUZZ_SRC) $(PKG_LIBS) -lm

$(BUILD)/fuzz/corpus_scene: $(wildcard scenes/*.json tests/scenes/*.json)
	@mkdir -p $@ && cp $^ $@/

fuzz: deps-fuzz $(BUILD)/fuzz/fast/fuzz_scene $(BUILD)/fuzz/fast/fuzz_mesh $(BUILD)/fuzz/fuzz_mesh \
      $(BUILD)/fuzz/corpus_scene
	@mkdir -p $(BUILD)/fuzz/corpus_mesh $(BUILD)/fuzz/artifacts $(BUILD)/fuzz/logs
	for f in tests/scenes/*.ply; do { printf '\000'; cat $$f; } > $(BUILD)/fuzz/corpus_mesh/$$(basename $$f); done
	for f in tests/scenes/*.obj; do { printf '\001'; cat $$f; } > $(BUILD)/fuzz/corpus_mesh/$$(basename $$f); done
	for f in tests/fuzz/seeds/*.gltf; do { printf '\002'; cat $$f; } > $(BUILD)/fuzz/corpus_mesh/$$(basename $$f); done
	for f in tests/fuzz/seeds/*.gltf; do { printf '\032'; cat $$f; } > $(BUILD)/fuzz/corpus_mesh/shape_$$(basename $$f); done
	for f in tests/fuzz/seeds/*.glb; do { printf '\016'; cat $$f; } > $(BUILD)/fuzz/corpus_mesh/$$(basename $$f); done
	for f in tests/fuzz/seeds/*.glb; do { printf '\046'; cat $$f; } > $(BUILD)/fuzz/corpus_mesh/shape_$$(basename $$f); done
	$(FUZZ_NICE) $(BUILD)/fuzz/fast/fuzz_scene $(FUZZ_CAMPAIGN_OPTS) $(BUILD)/fuzz/corpus_scene \
	  > $(BUILD)/fuzz/logs/scene.log 2>&1 & scene=$$!; \
	$(FUZZ_MESH_ENV) $(FUZZ_NICE) $(BUILD)/fuzz/fast/fuzz_mesh $(FUZZ_CAMPAIGN_OPTS) -detect_leaks=0 \
	  $(BUILD)/fuzz/corpus_mesh > $(BUILD)/fuzz/logs/mesh.log 2>&1; mesh=$$?; \
	wait $$scene; scene=$$?; tail -n 2 $(BUILD)/fuzz/logs/scene.log $(BUILD)/fuzz/logs/mesh.log; \
	test $$scene = 0 && test $$mesh = 0
	$(FUZZ_NICE) $(BUILD)/fuzz/fuzz_mesh $(FUZZ_OPTS) $(BUILD)/fuzz/corpus_mesh/* \
	  > $(BUILD)/fuzz/logs/mesh_leaks.log 2>&1 || { tail -n 40 $(BUILD)/fuzz/logs/mesh_leaks.log; exit 1; }
	@if [ -n "$$(ls $(BUILD)/fuzz/artifacts)" ]; then ls -l $(BUILD)/fuzz/artifacts; exit 1; fi

fuzz-ci: deps-fuzz $(BUILD)/fuzz/fuzz_scene $(BUILD)/fuzz/fuzz_mesh $(BUILD)/fuzz/corpus_scene
	$(BUILD)/fuzz/fuzz_scene -max_total_time=20 -timeout=10 -rss_limit_mb=4096 \
	  -artifact_prefix=$(BUILD)/fuzz/ $(BUILD)/fuzz/corpus_scene
	$(BUILD)/fuzz/fuzz_scene -timeout=10 tests/fuzz/regressions/scene_*
	$(BUILD)/fuzz/fuzz_mesh -timeout=10 tests/fuzz/regressions/mesh_*

# make fuzz-campaign: the long campaign (docs/fuzzing.md, "Campaigns"): both nosan harnesses at
# once for FUZZ_CAMPAIGN_SECONDS, one process each (tests/fuzz/campaign.sh; corpora, logs and
# coverage over time in build/fuzz/campaign/), then every corpus input and every artifact run once
# through the full ASan+UBSan builds (tests/fuzz/replay.sh; the mesh replay is also the leak pass).
FUZZ_CAMPAIGN_SECONDS ?= 3600
FUZZ_CDIR := $(BUILD)/fuzz/campaign
fuzz-campaign: deps-fuzz $(BUILD)/fuzz/nosan/fuzz_scene $(BUILD)/fuzz/nosan/fuzz_mesh \
               $(BUILD)/fuzz/fuzz_scene $(BUILD)/fuzz/fuzz_mesh
	@mkdir -p $(FUZZ_CDIR)/corpus_scene $(FUZZ_CDIR)/corpus_mesh $(FUZZ_CDIR)/artifacts
	cp scenes/*.json tests/scenes/*.json $(FUZZ_CDIR)/corpus_scene/
	for f in tests/scenes/*.ply; do { printf '\000'; cat $$f; } > $(FUZZ_CDIR)/corpus_mesh/$$(basename $$f); done
	for f in tests/scenes/*.obj; do { printf '\001'; cat $$f; } > $(FUZZ_CDIR)/corpus_mesh/$$(basename $$f); done
	for f in tests/fuzz/seeds/*.gltf tests/scenes/*.gltf; do { printf '\002'; cat $$f; } > $(FUZZ_CDIR)/corpus_mesh/$$(basename $$f); done
	tests/fuzz/campaign.sh scene $(FUZZ_CAMPAIGN_SECONDS) & scene=$$!; \
	tests/fuzz/campaign.sh mesh $(FUZZ_CAMPAIGN_SECONDS); wait $$scene
	$(FUZZ_NICE) tests/fuzz/replay.sh scene $(BUILD)/fuzz/fuzz_scene $(FUZZ_CDIR)/replay_scene.log \
	  $(FUZZ_CDIR)/corpus_scene/* $$(ls $(FUZZ_CDIR)/artifacts/scene-* 2>/dev/null); s=$$?; \
	$(FUZZ_NICE) tests/fuzz/replay.sh mesh $(BUILD)/fuzz/fuzz_mesh $(FUZZ_CDIR)/replay_mesh.log \
	  $(FUZZ_CDIR)/corpus_mesh/* $$(ls $(FUZZ_CDIR)/artifacts/mesh-* 2>/dev/null); m=$$?; \
	test $$s = 0 && test $$m = 0

deps-fuzz:
	@bash tools/deps.sh $(FUZZ_DEB_PKGS)

clean:
	rm -rf $(BUILD)
