# rayd — one non-recursive makefile.
#   make            build build/rayd
#   make deps       install the Debian packages the build and tests need
#   make run        deps + build + start rayd serve with the built-in default scene
#   make render     deps + build + render the default scene to build/out/
#   make test       deps + build + every test; ends with "N passed, N failed"
#   make bench      benchmarks -> tests/bench/RESULTS.md
#   make asan|ubsan the tests under a sanitizer (build/asan, build/ubsan)
#   make DEVELOPER=1 adds -Werror

BUILD ?= build
CC ?= cc
SAN ?=

DEB_PKGS := pkg-config chromium libembree-dev libopenexr-dev libcjson-dev libpng-dev \
            libzstd-dev zlib1g-dev libassimp-dev libstb-dev libmicrohttpd-dev \
            nettle-dev libturbojpeg0-dev curl python3-websockets python3-numpy \
            python3-zstandard python3-jsonschema node-ws

WARN := -Wall -Wextra -Wshadow -Wpointer-arith -Wstrict-prototypes \
        -Wmissing-prototypes -Wmissing-declarations -Wold-style-definition \
        -Wformat=2 -Wundef -Wwrite-strings -Wvla -Wcast-align \
        -Wimplicit-fallthrough -Wredundant-decls -Wnested-externs \
        -Wno-unused-parameter
ifeq ($(DEVELOPER),1)
WARN += -Werror
endif

OPT ?= -O2 -g
PKG_CFLAGS = $(shell pkg-config --cflags OpenEXR 2>/dev/null) $(shell pkg-config --cflags stb 2>/dev/null)
CFLAGS_ALL = -std=gnu11 $(OPT) $(WARN) -fno-math-errno -pthread \
             -Iserver -Itests $(PKG_CFLAGS) $(if $(SAN),-fsanitize=$(SAN) -fno-omit-frame-pointer -fno-sanitize-recover=all) $(CFLAGS)
LIBS = -lembree3 -lOpenEXRCore-3_1 -lcjson -lpng16 -lassimp -lstb -lmicrohttpd -lnettle \
       -lturbojpeg -lzstd -lz -lm -lpthread
LDFLAGS_ALL = -pthread $(if $(SAN),-fsanitize=$(SAN)) $(LDFLAGS)

SRC := $(shell find server -name '*.c' | sort)
LIB_SRC := $(filter-out server/main.c,$(SRC))
LIB_OBJ := $(LIB_SRC:%.c=$(BUILD)/obj/%.o)
MAIN_OBJ := $(BUILD)/obj/server/main.o

TEST_SRC := $(shell find tests -name 'test_*.c' | sort)
TEST_BIN := $(TEST_SRC:%.c=$(BUILD)/%)
TESTLIB_SRC := $(shell find tests -name 'lib_*.c' | sort)
TESTLIB_OBJ := $(TESTLIB_SRC:%.c=$(BUILD)/obj/%.o)

BENCH_SRC := $(shell find tests/bench -name 'bench_*.c' 2>/dev/null | sort)
BENCH_BIN := $(BENCH_SRC:%.c=$(BUILD)/%)

.PHONY: all deps run render test bench asan ubsan clean format check-includes
.DEFAULT_GOAL := all
.SECONDARY:

all: $(BUILD)/rayd

$(BUILD)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -MMD -MP -c $< -o $@

$(BUILD)/librayd.a: $(LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(BUILD)/rayd: $(MAIN_OBJ) $(BUILD)/librayd.a
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(LIBS)

$(BUILD)/libtesthelp.a: $(TESTLIB_OBJ)
	@rm -f $@
	ar rcs $@ $^ $(if $(TESTLIB_OBJ),,)

$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(BUILD)/libtesthelp.a $(BUILD)/librayd.a
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(LIBS)

deps:
	@missing=""; for p in $(DEB_PKGS); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	  echo "make deps: installing$$missing"; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing >/dev/null || exit 1; \
	fi

run: deps
	@$(MAKE) --no-print-directory all
	@echo "make run: rayd serve with the built-in default scene (builtin:cornell); Ctrl-C stops it"
	$(BUILD)/rayd serve --port $${PORT:-8080} --default-scene builtin:cornell \
	    $$([ -d ../shared/scenes ] && echo --scene-root ../shared/scenes)

render: deps
	@$(MAKE) --no-print-directory all
	@mkdir -p $(BUILD)/out
	$(BUILD)/rayd render builtin:cornell --width 512 --height 512 --spp 256 \
	    --exposure 1.5 --out $(BUILD)/out/cornell.exr --out $(BUILD)/out/cornell.png

test: deps
	@$(MAKE) --no-print-directory all $(TEST_BIN)
	@BUILD=$(BUILD) sh tests/run.sh

bench: deps
	@$(MAKE) --no-print-directory all $(BENCH_BIN)
	@BUILD=$(BUILD) sh tests/bench/run.sh

# make accuracy: error against time for each setting, the error estimate
# against the truth, adaptive sampling, Blender Cycles side by side and the
# spectral reference against RGB rendering ->
# tests/bench/ACCURACY.md and tests/bench/accuracy/*.png. accuracy-deps
# installs Debian's blender (3.4.1, large) for the Cycles comparison; make
# test never needs it.
.PHONY: accuracy accuracy-deps
accuracy: deps accuracy-deps
	@$(MAKE) --no-print-directory all $(BUILD)/tests/accuracy/accuracy_report $(BUILD)/tests/bench/bench_spectral
	$(BUILD)/tests/accuracy/accuracy_report --out tests/bench/ACCURACY.md --plots tests/bench/accuracy
	$(BUILD)/tests/bench/bench_spectral tests/bench/ACCURACY.md

# make vendor: the web viewer's zstd decoder from npm (zstddec at the
# version tests/browser/package-lock.json pins) into clients/web/vendor/,
# committed so make run needs no npm; the browser tests check the copy.
.PHONY: vendor
vendor:
	PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --prefix tests/browser --no-audit --no-fund
	cp tests/browser/node_modules/zstddec/dist/zstddec.mjs clients/web/vendor/zstddec.mjs
	cp tests/browser/node_modules/zstddec/LICENSE clients/web/vendor/zstddec.LICENSE

accuracy-deps:
	@dpkg-query -W -f='$${Status}\n' blender 2>/dev/null | grep -q 'install ok installed' || { \
	  if [ "$$(id -u)" = 0 ]; then SUDO=; else SUDO=sudo; fi; \
	  echo "make accuracy-deps: installing blender"; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends blender >/dev/null; }

asan:
	@$(MAKE) --no-print-directory test BUILD=build/asan SAN=address OPT="-O1 -g"

ubsan:
	@$(MAKE) --no-print-directory test BUILD=build/ubsan SAN=undefined OPT="-O1 -g"

format:
	clang-format -i $(SRC) $(TEST_SRC) $(TESTLIB_SRC)

clean:
	rm -rf build

-include $(LIB_OBJ:.o=.d) $(MAIN_OBJ:.o=.d) $(TEST_SRC:%.c=$(BUILD)/obj/%.d) $(TESTLIB_OBJ:.o=.d) \
         $(BENCH_SRC:%.c=$(BUILD)/obj/%.d) $(BUILD)/obj/tests/accuracy/accuracy_report.d
