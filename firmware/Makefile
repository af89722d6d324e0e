# imulogd firmware build.
#
#   make            build/imulogd, build/libimusim.so, build/imusim, build/tools/* (test clients)
#   make check      C unit tests (cmocka) under AddressSanitizer + UBSan, then under valgrind
#   make asan       build/asan/imulogd (sanitizers; run under imusim with
#                   ASAN_OPTIONS=verify_asan_link_order=0 because libimusim.so is preloaded first)
#   make CROSS_COMPILE=aarch64-linux-gnu-
#                   build-aarch64/imulogd only (no simulator, no tests): CC = $(CROSS_COMPILE)gcc,
#                   libgpiod from the target's pkg-config directory (PKG_CONFIG_LIBDIR, default
#                   /usr/lib/aarch64-linux-gnu/pkgconfig; Debian: gcc-aarch64-linux-gnu and
#                   libgpiod-dev:arm64). docs/config.md, "Cross-compiling".
#
# Layout: src/*.c is the daemon (src/main.c holds main()); sim/*.c is the simulated-chip preload
# library, except sim/imusim.c, the wrapper executable; sim/scenario.c is linked into both;
# tests/test_*.c are cmocka unit tests, each linked against the daemon objects without main.o;
# a simulator test (tests/test_sim_*.c) #includes the model .c files it tests (they are free of
# interposition and of real clocks, so this links cleanly).

CC       ?= cc
# Cross build: CROSS_COMPILE=<triplet>- (e.g. aarch64-linux-gnu-) builds only the daemon, into
# build-<arch>, with the target's libgpiod (PKG_CONFIG_LIBDIR) instead of the build machine's.
CROSS_COMPILE ?=
ifneq ($(CROSS_COMPILE),)
TRIPLET           := $(CROSS_COMPILE:%-=%)
CC                := $(CROSS_COMPILE)gcc
PKG_CONFIG_LIBDIR ?= /usr/lib/$(TRIPLET)/pkgconfig
PKG_CONFIG        := PKG_CONFIG_PATH= PKG_CONFIG_LIBDIR=$(PKG_CONFIG_LIBDIR) pkg-config
else
PKG_CONFIG        := pkg-config
endif
VERSION  := $(shell cat ../VERSION 2>/dev/null || echo 0.0.0)
WARN     := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wformat=2
CPPFLAGS += -D_GNU_SOURCE -DIMULOG_VERSION='"$(VERSION)"' -Isrc
CFLAGS   ?= -O2 -g
CFLAGS   += -std=c11 $(WARN)
SANFLAGS := -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all

GPIOD_CFLAGS := $(shell $(PKG_CONFIG) --cflags libgpiod 2>/dev/null)
GPIOD_LIBS   := $(shell $(PKG_CONFIG) --libs libgpiod 2>/dev/null || echo -lgpiod)
CMOCKA_LIBS  := $(shell pkg-config --libs cmocka 2>/dev/null || echo -lcmocka)

ifneq ($(CROSS_COMPILE),)
B := build-$(firstword $(subst -, ,$(CROSS_COMPILE)))
else
B := build
endif
A := build/asan

DAEMON_SRC := $(wildcard src/*.c)
LIB_SRC    := $(filter-out src/main.c,$(DAEMON_SRC))
SIM_SRC    := $(filter-out sim/imusim.c,$(wildcard sim/*.c))
TEST_SRC   := $(wildcard tests/test_*.c)
CLIENT_SRC := tools/gpio_watch.c
HDRS       := $(wildcard src/*.h sim/*.h tests/*.h)

DAEMON_OBJ := $(DAEMON_SRC:%.c=$(B)/%.o)
LIB_OBJ    := $(LIB_SRC:%.c=$(B)/%.o)
SIM_OBJ    := $(SIM_SRC:%.c=$(B)/pic/%.o)
ASAN_OBJ   := $(DAEMON_SRC:%.c=$(A)/%.o)
ASAN_LIB   := $(LIB_SRC:%.c=$(A)/%.o)
TESTS      := $(TEST_SRC:tests/%.c=$(B)/tests/%)
ASAN_TESTS := $(TEST_SRC:tests/%.c=$(A)/tests/%)
CLIENTS    := $(CLIENT_SRC:tools/%.c=$(B)/tools/%)

TOOLS      := $(B)/imusim_gen

.PHONY: all asan check clean
ifneq ($(CROSS_COMPILE),)
all: $(B)/imulogd
else
all: $(B)/imulogd $(B)/libimusim.so $(B)/imusim $(TOOLS) $(CLIENTS)
endif

$(B)/imulogd: $(DAEMON_OBJ)
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $^ $(GPIOD_LIBS) -lm

$(B)/libimusim.so: $(SIM_OBJ)
	$(CC) $(CFLAGS) $(LDFLAGS) -shared -o $@ $^ -ldl -lm -lpthread

# Tools (tools/*.c -> build/NAME): small host programs built from the simulator sources they
# name in TOOL_SRCS_NAME (plain objects, no interposition).  TOOLS is defined above `all`.
TOOL_SRCS_imusim_gen := sim/signal.c sim/noise.c sim/scenario.c

$(B)/imusim_gen: tools/imusim_gen.c $(TOOL_SRCS_imusim_gen) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -iquote sim $(CFLAGS) -o $@ $< $(TOOL_SRCS_imusim_gen) -lm

$(B)/imusim: $(B)/sim/imusim.o $(B)/pic/sim/scenario.o
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $^ -lm

$(B)/%.o: %.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(GPIOD_CFLAGS) $(CFLAGS) -c -o $@ $<

$(B)/pic/%.o: %.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -iquote sim $(CFLAGS) -fPIC -fvisibility=hidden -c -o $@ $<

$(B)/sim/imusim.o: sim/imusim.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -iquote sim $(CFLAGS) -c -o $@ $<

$(B)/tests/%: tests/%.c $(LIB_OBJ) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -iquote sim $(GPIOD_CFLAGS) $(CFLAGS) -o $@ $< $(LIB_OBJ) $(CMOCKA_LIBS) $(GPIOD_LIBS) -lm

# Test clients (CLIENT_SRC -> build/tools/NAME, linked with libgpiod): programs the Python
# tests run under imusim.
$(B)/tools/%: tools/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(GPIOD_CFLAGS) $(CFLAGS) -o $@ $< $(GPIOD_LIBS)

asan: $(A)/imulogd $(ASAN_TESTS)

$(A)/imulogd: $(ASAN_OBJ)
	$(CC) $(CFLAGS) $(SANFLAGS) $(LDFLAGS) -o $@ $^ $(GPIOD_LIBS) -lm

$(A)/%.o: %.c $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(GPIOD_CFLAGS) $(CFLAGS) $(SANFLAGS) -c -o $@ $<

$(A)/tests/%: tests/%.c $(ASAN_LIB) $(HDRS)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -iquote sim $(GPIOD_CFLAGS) $(CFLAGS) $(SANFLAGS) -o $@ $< $(ASAN_LIB) $(CMOCKA_LIBS) $(GPIOD_LIBS) -lm

# Unit tests: every test binary under sanitizers, then the plain build under valgrind.
check: asan $(TESTS)
	@set -e; for t in $(ASAN_TESTS); do echo "== $$t"; $$t; done
	@set -e; for t in $(TESTS); do echo "== valgrind $$t"; \
	  valgrind -q --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite,indirect $$t; done

clean:
	rm -rf $(B) build-*
