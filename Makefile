# waterlight: make deps | all | run | test | bench | sanitize | clean
# Every host/*.c except main.c goes into the library that the renderer, the tests and the
# bench link; each tests/test_*.c is one cmocka binary.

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
BENCH_DEB_PKGS := libembree-dev

PKG_CFLAGS = $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
PKG_LIBS   = $(shell pkg-config --libs $(PKGS) 2>/dev/null)
CPPFLAGS += -DCL_TARGET_OPENCL_VERSION=120 -DWL_KERNEL_DIR='"$(KDIR)"' -iquote host -iquote kernels
OPT      ?= -O2 -g
SAN      ?=
WARN     := -Wall -Wextra -Werror
CFLAGS   += -std=c11 $(WARN) $(OPT) $(SAN) $(PKG_CFLAGS)
CXXFLAGS += -std=c++17 $(WARN) $(OPT) $(SAN) $(PKG_CFLAGS)
LDLIBS   += $(PKG_LIBS) -lstdc++ -lm -lpthread $(SAN)

LIB_C   := $(filter-out host/main.c,$(wildcard host/*.c))
LIB_CXX := $(wildcard host/*.cpp)
LIB_OBJ := $(LIB_C:%.c=$(BUILD)/%.o) $(LIB_CXX:%.cpp=$(BUILD)/%.o)
TEST_SRC := $(wildcard tests/test_*.c)
TEST_AUX := $(filter-out $(TEST_SRC),$(wildcard tests/*.c))
TEST_BIN := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)
HDRS := $(wildcard host/*.h kernels/shared/*.h tests/*.h)

export POCL_CACHE_DIR ?= $(abspath $(BUILD)/pocl-cache)
export WL_KERNEL_DIR ?= $(KDIR)
export WL_BIN := $(abspath $(BUILD)/waterlight)

.PHONY: all deps deps-bench run test unit bench sanitize clean
all: $(BUILD)/waterlight

deps:
	@bash tools/deps.sh $(DEB_PKGS)

deps-bench:
	@bash tools/deps.sh $(DEB_PKGS) $(BENCH_DEB_PKGS)

$(BUILD)/%.o: %.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/%.o: %.cpp $(HDRS)
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@

$(BUILD)/waterlight: $(BUILD)/host/main.o $(LIB_OBJ)
	$(CC) $(CFLAGS) -o $@ $^ $(LDLIBS)

$(BUILD)/tests/%: tests/%.c $(TEST_AUX) $(LIB_OBJ) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(CFLAGS) -Itests -o $@ $< $(TEST_AUX) $(LIB_OBJ) $(LDLIBS)

run: deps all
	@mkdir -p out
	$(BUILD)/waterlight render scenes/pool.json -o out/pool.exr -o out/pool.png

# Unit and kernel tests; cmocka prints a summary per binary, tools/run-tests.sh totals them.
test: deps $(TEST_BIN) $(BUILD)/waterlight
	@bash tools/run-tests.sh $(TEST_BIN)

unit: $(TEST_BIN) $(BUILD)/waterlight
	@bash tools/run-tests.sh $(TEST_BIN)

$(BUILD)/wl_bench: tools/bench.c tools/bench_render.c $(LIB_OBJ) $(HDRS)
	$(CC) $(CPPFLAGS) $(CFLAGS) -o $@ tools/bench.c tools/bench_render.c $(LIB_OBJ) $(LDLIBS) -lembree3

bench: deps-bench all $(BUILD)/wl_bench
	$(BUILD)/wl_bench

# Host code with AddressSanitizer + UBSan, running the unit tests.
sanitize: deps
	$(MAKE) BUILD=$(BUILD)/san OPT="-O1 -g" \
	  SAN="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" unit

clean:
	rm -rf $(BUILD)
