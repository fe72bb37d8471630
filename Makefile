# segcast -- build, test, demo, bench.  `make help` lists the targets.
#
# Everything is built under build/.  Library code: C99, -Wall -Wextra
# -Wpedantic -Werror.  The SIMD files (lib/simd/*_ISA.c) get their ISA flags
# one file at a time; the library as a whole is never built with
# -march=native.

PREFIX  ?= /usr/local
DESTDIR ?=
LIBDIR  ?= $(PREFIX)/lib
INCDIR  ?= $(PREFIX)/include
BINDIR  ?= $(PREFIX)/bin
MANDIR  ?= $(PREFIX)/share/man

CC      ?= cc
AR      ?= ar
PYTHON  ?= python3
B       ?= build
VERSION := $(shell sed -n 's/^\#define SEGCAST_VERSION_STRING "\(.*\)"/\1/p' include/segcast.h)
SOMAJOR := 0

OPT      ?= -O2
WARN     := -std=c99 -Wall -Wextra -Wpedantic -Werror
CPPFLAGS += -D_POSIX_C_SOURCE=200809L -Iinclude -Ilib -I$(B)
CFLAGS   += $(OPT) -g -fPIC -fvisibility=hidden -ffp-contract=off $(WARN)
LDLIBS_LIB := -lm -lpthread -ldl
PNG_CFLAGS := $(shell pkg-config --cflags libpng 2>/dev/null)
PNG_LIBS   := $(shell pkg-config --libs libpng 2>/dev/null || echo -lpng) -lz
# The CLI's NRRD reader: the bzip2 encoding.
BZ2_LIBS   := -lbz2

ISA_FLAGS_sse2   := -msse2
ISA_FLAGS_avx2   := -mavx2 -mfma
ISA_FLAGS_avx512 := -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma

LIB_SRC  := $(sort $(wildcard lib/*.c))
SIMD_SRC := $(sort $(wildcard lib/simd/*.c))
CL_SRC   := $(sort $(wildcard cl/*.cl))
LIB_OBJ  := $(LIB_SRC:%.c=$(B)/%.o) $(SIMD_SRC:%.c=$(B)/%.o) $(B)/lib/cl_embedded.o

# The standard scenes (tools/scenes: the table, the timing protocol, the
# cached reference) are shared by `segcast demo` and tools/bench.
CLI_SRC  := $(sort $(wildcard tools/segcast/*.c tools/scenes/*.c))
CLI_OBJ  := $(CLI_SRC:%.c=$(B)/%.o)
CLI_HDR  := $(wildcard tools/segcast/*.h tools/scenes/*.h)

CTEST_SRC := $(sort $(wildcard tests/c/test_*.c))
CTEST_BIN := $(CTEST_SRC:tests/c/%.c=$(B)/tests/%)

.PHONY: all lib cli tests check demo bench report fuzz check-sanitize install \
        deps venv clean help
all: lib cli

help:
	@echo "make            build build/libsegcast.so.0, .a, segcast.pc, build/segcast"
	@echo "make demo       render the default scene to demo.png, print times and error"
	@echo "make check      build and run every test (C, CLI, Python)"
	@echo "make check-nvptx  the OpenCL kernels compiled for NVIDIA GPUs (nvptx64)"
	@echo "make gpu-bench  the GPU benchmark (docs/gpu.md)"
	@echo "make bench      the standard scenes: speed next to error (build/segcast-bench)"
	@echo "make report     docs/report.md: speed against error, plots"
	@echo "make dask-bench segcast.dask on a 1024^3 zarr volume (docs/dask.md)"
	@echo "make fuzz       each fuzz target for a minute"
	@echo "make check-sanitize  the C and CLI tests under ASan+UBSan"
	@echo "make check-abi  abidiff and struct layouts against tests/abi baselines"
	@echo "make install    PREFIX=$(PREFIX) DESTDIR=$(DESTDIR)"

lib: $(B)/libsegcast.so.$(SOMAJOR) $(B)/libsegcast.so $(B)/libsegcast.a $(B)/segcast.pc
cli: $(B)/segcast

# --- library -------------------------------------------------------------

$(B)/lib/%.o: lib/%.c include/segcast.h $(wildcard lib/*.h lib/simd/*.h lib/kernel/*.h)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

# lib/simd/NAME_ISA.c: compiled with that ISA's flags only, and with the
# math flags that let GCC inline floor and sqrt and vectorise branch-free
# loops (lib/simd/ray_setup.h); neither changes a computed value: the
# library reads no errno and no floating-point exception flag.
SIMD_MATH_FLAGS := -fno-math-errno -fno-trapping-math
$(B)/lib/simd/%.o: lib/simd/%.c include/segcast.h lib/internal.h lib/compose.h lib/fixed_lattice.h $(wildcard lib/simd/*.h lib/kernel/*.h)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(ISA_FLAGS_$(lastword $(subst _, ,$*))) $(SIMD_MATH_FLAGS) -c $< -o $@

# The OpenCL kernels are embedded as strings, so an installed library needs
# no kernel files.
$(B)/embed_cl: tools/embed_cl.c
	@mkdir -p $(@D)
	$(CC) -std=c99 -O1 -Wall -Wextra -Werror $< -o $@
# The kernels include the shared headers of lib/kernel/, inlined here.
$(B)/lib/cl_embedded.c: $(B)/embed_cl $(CL_SRC) $(wildcard lib/kernel/*.h)
	@mkdir -p $(@D)
	$(B)/embed_cl $@ -I lib $(CL_SRC)
$(B)/lib/cl_embedded.o: $(B)/lib/cl_embedded.c
	$(CC) $(CPPFLAGS) $(CFLAGS) -Wno-overlength-strings -c $< -o $@

$(B)/libsegcast.so.$(SOMAJOR): $(LIB_OBJ) lib/segcast.map
	$(CC) $(LDFLAGS) -shared -Wl,-soname,libsegcast.so.$(SOMAJOR) -Wl,--version-script=lib/segcast.map \
	  -Wl,--no-undefined $(LIB_OBJ) -o $@ $(LDLIBS_LIB)
$(B)/libsegcast.so: $(B)/libsegcast.so.$(SOMAJOR)
	ln -sf libsegcast.so.$(SOMAJOR) $@
$(B)/libsegcast.a: $(LIB_OBJ)
	rm -f $@
	$(AR) rcs $@ $(LIB_OBJ)
# segcast.pc names the install paths, so it is remade whenever PREFIX,
# LIBDIR or INCDIR differ from those it was made with (`make` then `make
# install PREFIX=X` must not install a .pc that points at /usr/local): the
# stamp below is rewritten only when they change.
PC_VARS := $(PREFIX)|$(LIBDIR)|$(INCDIR)|$(VERSION)
$(B)/segcast.pc.vars: FORCE
	@mkdir -p $(@D)
	@[ "$$(cat $@ 2>/dev/null)" = '$(PC_VARS)' ] || printf '%s\n' '$(PC_VARS)' > $@
FORCE:
.PHONY: FORCE
$(B)/segcast.pc: tools/segcast.pc.in $(B)/segcast.pc.vars
	sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@LIBDIR@|$(LIBDIR)|g' \
	    -e 's|@INCDIR@|$(INCDIR)|g' -e 's|@VERSION@|$(VERSION)|g' $< > $@

# --- command-line tool -----------------------------------------------------

$(B)/tools/segcast/%.o: tools/segcast/%.c include/segcast.h $(CLI_HDR)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) -Itools/segcast -Itools/scenes $(PNG_CFLAGS) $(CFLAGS) -c $< -o $@
$(B)/tools/scenes/%.o: tools/scenes/%.c include/segcast.h $(CLI_HDR)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) -Itools/segcast -Itools/scenes $(CFLAGS) -c $< -o $@
$(B)/segcast: $(CLI_OBJ) $(B)/libsegcast.a
	$(CC) $(LDFLAGS) $(CLI_OBJ) $(B)/libsegcast.a -o $@ $(PNG_LIBS) $(BZ2_LIBS) $(LDLIBS_LIB)

# --- tests -----------------------------------------------------------------

# C tests link the static library, so they may also test internals.
$(B)/tests/%: tests/c/%.c $(wildcard tests/c/*.h) $(B)/libsegcast.a
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) -Itests/c $(CFLAGS) $(LDFLAGS) -Wno-unused-function $< $(B)/libsegcast.a -o $@ $(LDLIBS_LIB)
tests: $(CTEST_BIN)
# test_opencl reads ch2.nii.gz with zlib.
$(B)/tests/test_opencl: LDLIBS_LIB += -lz
# test_render reads ch2.nii.gz itself.
$(B)/tests/test_render: LDLIBS_LIB += -lz

# --- set-up: system packages, Python venv --------------------------------------

$(B)/.deps-ok: tools/setup-deps.sh
	@mkdir -p $(B)
	sh tools/setup-deps.sh
	@touch $@
deps: $(B)/.deps-ok

VENV ?= build/venv
$(VENV)/.ok: tools/setup-venv.sh bindings/python/pyproject.toml | $(B)/.deps-ok
	sh tools/setup-venv.sh $(VENV) $(PYTHON)
	@touch $@
# The bindings link libsegcast.a and compile against the header: reinstall
# them when either, or their own sources, change.
$(VENV)/.ok: $(B)/libsegcast.a include/segcast.h bindings/python/setup.py \
  bindings/python/segcast_build.py \
  $(filter-out %/_libpath.py,$(wildcard bindings/python/segcast/*.py))
venv: $(VENV)/.ok

# --- the two commands of the README --------------------------------------------

# make check: every test, then the same C and CLI tests under ASan+UBSan
# (with allocation-failure injection), valgrind and TSan, then each fuzz
# target for a short fixed time on the committed corpus (tests/sanitize.mk).
check: $(B)/.deps-ok
	$(MAKE) all tests bench-bin
	$(MAKE) check-nvptx
	$(MAKE) $(VENV)/.ok
	sh tests/run.sh
	$(MAKE) check-abi
	$(MAKE) check-sanitize
	$(MAKE) check-fuzz

# make dask-bench: segcast.dask on a 1024^3 zarr volume, 4/2/1 workers of
# 512 MB, against the single-process render (docs/dask.md); DASK_BENCH_DIR
# holds the 2 GB of zarr and memmap it writes once.
DASK_BENCH_DIR ?= $(B)/dask-bench
dask-bench: $(VENV)/.ok
	$(VENV)/bin/python tools/dask/bench.py $(DASK_BENCH_DIR) 1024 256
.PHONY: dask-bench

demo: $(B)/.deps-ok
	$(MAKE) all
	$(B)/segcast demo -o demo.png

# --- further targets (their recipes live beside their code) -------------------

-include tools/bench/bench.mk tools/report/report.mk tests/fuzz/fuzz.mk tests/sanitize.mk \
  tests/abi/abi.mk
-include tests/gpu/gpu.mk

# --- install -------------------------------------------------------------------

install: all
	install -d $(DESTDIR)$(LIBDIR) $(DESTDIR)$(INCDIR) $(DESTDIR)$(BINDIR) \
	  $(DESTDIR)$(LIBDIR)/pkgconfig $(DESTDIR)$(MANDIR)/man1 $(DESTDIR)$(MANDIR)/man3
	install -m 644 include/segcast.h $(DESTDIR)$(INCDIR)/
	install -m 755 $(B)/libsegcast.so.$(SOMAJOR) $(DESTDIR)$(LIBDIR)/
	ln -sf libsegcast.so.$(SOMAJOR) $(DESTDIR)$(LIBDIR)/libsegcast.so
	install -m 644 $(B)/libsegcast.a $(DESTDIR)$(LIBDIR)/
	install -m 644 $(B)/segcast.pc $(DESTDIR)$(LIBDIR)/pkgconfig/
	install -m 755 $(B)/segcast $(DESTDIR)$(BINDIR)/
	for f in man/*.1; do [ -e "$$f" ] && install -m 644 $$f $(DESTDIR)$(MANDIR)/man1/; done; true
	for f in man/*.3; do [ -e "$$f" ] && install -m 644 $$f $(DESTDIR)$(MANDIR)/man3/; done; true
	sh tools/man-links.sh man $(DESTDIR)$(MANDIR)/man3

clean:
	rm -rf $(B)
