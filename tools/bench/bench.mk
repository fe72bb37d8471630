# tools/bench/bench.mk -- `make bench` (included by the Makefile): the
# standard scenes of docs/scenes.md, speed next to error.
#
# Writes build/bench/bench.md (the table, with date, CPU model and git
# revision, and the goals worked out) and build/bench/bench.json (every
# figure), plus the images under build/bench/ for a visual check.  The
# references (TRC at step 1/16 on the scalar oracle, exact) are cached in
# build/bench-cache/, so a rerun only renders the timed frames.  Ratios are
# only meaningful within one run.
#
#   ch2-anterior 512x512 step 0.5, BENCH_THREADS threads: TRC and SRC (S=3,
#     M=3) with the default early termination (1 - 2^-9) and exact
#     (early_stop 1), and the sampling microbenchmark, for scalar and each
#     SIMD ISA the CPU runs; fixed SRC n=3 on the best ISA; TRC at step 50
#     (ns per ray: the cost of ray setup); OpenCL when a platform exists;
#     VTK's vtkFixedPointVolumeRayCastMapper (tools/bench/vtk_bench.py, in
#     build/bench-venv, set up by tools/bench/setup-bench.sh), and shaded
#     (--shade: PSNR of segcast render --shade against VTK's fixed-point and
#     GPU mappers with ShadeOn, build/bench/vtk-shade.json; docs/shade keeps
#     the report's copy).
#   the baseline: the segcast of git revision BENCH_BASELINE (before the
#     float32 SIMD path), built into build/bench-baseline, its TRC timed in
#     rounds alternating with this build's (tools/bench/paired.py).
#   ch2-anterior, best ISA: TRC and SRC unshaded and shaded (vtkVolumeProperty's
#     defaults) in one run (--shading off,on: their frames alternate round by
#     round, the cost is the median of the rounds' ratios); a MIP (TRC) with
#     and without skipping;
#     back to front right after front to back, both early_stop 1.
#   the other scenes: TRC and SRC on the best ISA.

# The program: build/segcast-bench (tools/bench/*.c), linked with the
# static library (the experimental segcast_sample_benchmark is in no
# shared library) and the segcast tool's files but main.c (the volume
# readers, the PNG writer, tools/scenes).  `make check` builds it for
# tests/cli/test_bench.py; `make install` does not install it.
BENCH_SRC := $(sort $(wildcard tools/bench/*.c))
BENCH_OBJ := $(BENCH_SRC:%.c=$(B)/%.o)
BENCH_TOOL_LIB := $(B)/tools/libsegcast-tool.a
$(B)/tools/bench/%.o: tools/bench/%.c include/segcast.h $(CLI_HDR) $(wildcard tools/bench/*.h)
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) -Itools/segcast -Itools/scenes $(CFLAGS) -c $< -o $@
$(BENCH_TOOL_LIB): $(filter-out $(B)/tools/segcast/main.o,$(CLI_OBJ))
	rm -f $@
	$(AR) rcs $@ $^
$(B)/segcast-bench: $(BENCH_OBJ) $(BENCH_TOOL_LIB) $(B)/libsegcast.a
	$(CC) $(LDFLAGS) $(BENCH_OBJ) $(BENCH_TOOL_LIB) $(B)/libsegcast.a -o $@ $(PNG_LIBS) \
	  $(BZ2_LIBS) $(LDLIBS_LIB)
bench-bin: $(B)/segcast-bench
.PHONY: bench-bin

BENCH_DIR     := $(B)/bench
BENCH_VENV    := $(B)/bench-venv
BENCH_THREADS ?= 2
BENCH_REPEAT  ?= 5
BENCH_RUN      = $(B)/segcast-bench --threads $(BENCH_THREADS) --repeat $(BENCH_REPEAT) \
                 --cache-dir $(B)/bench-cache
BENCH_JSON     = $(BENCH_DIR)/ch2-isa.json $(BENCH_DIR)/ch2-fixed.json \
                 $(BENCH_DIR)/ch2-step50.json $(BENCH_DIR)/paired.json \
                 $(BENCH_DIR)/ch2-opencl.json $(BENCH_DIR)/scenes.json $(BENCH_DIR)/vtk.json \
                 $(BENCH_MODES_JSON) $(BENCH_DIR)/tolerance.json
# Shading in one run with its pair (--shading off,on), MIP and back to
# front each run right after its pair (the ratios in bench.md's "Shading,
# MIP, back to front").  Best ISA: the stats say
# which ran (SIMD falls back to scalar for what it does not do).
BENCH_MODES_JSON = $(foreach f,shade mip mip-noskip ftb btf,$(BENCH_DIR)/ch2-$(f).json)
# The baseline of the goal "TRC >= 2.5x today's exact TRC": main before the
# float32 SIMD path (issue 11).  Built from `git archive`, once per revision.
BENCH_BASELINE ?= 2b1fe6d
BENCH_BASELINE_DIR := $(B)/bench-baseline

bench: $(B)/.deps-ok
	$(MAKE) all bench-bin
	sh tools/bench/setup-bench.sh $(BENCH_VENV) $(PYTHON)
	@mkdir -p $(BENCH_DIR)
	rm -f $(BENCH_JSON)
	$(BENCH_RUN) --scene ch2-anterior --method trc,src,sample --isa all --early-stop default,1 \
	  --save-images $(BENCH_DIR) --json $(BENCH_DIR)/ch2-isa.json
	$(BENCH_RUN) --scene ch2-anterior --method src-fixed --early-stop default,1 \
	  --json $(BENCH_DIR)/ch2-fixed.json
	$(BENCH_RUN) --scene ch2-anterior --method trc,src --shading off,on \
	  --json $(BENCH_DIR)/ch2-shade.json
	$(BENCH_RUN) --scene ch2-anterior --method trc,src-fixed --blend mip \
	  --json $(BENCH_DIR)/ch2-mip.json
	$(BENCH_RUN) --scene ch2-anterior --method trc --blend mip --no-skip \
	  --json $(BENCH_DIR)/ch2-mip-noskip.json
	$(BENCH_RUN) --scene ch2-anterior --method trc,src,src-fixed --early-stop 1 \
	  --json $(BENCH_DIR)/ch2-ftb.json
	$(BENCH_RUN) --scene ch2-anterior --method trc,src,src-fixed --early-stop 1 --back-to-front \
	  --json $(BENCH_DIR)/ch2-btf.json
	$(BENCH_RUN) --scene ch2-anterior --method trc,sample --step 50 --early-stop default,1 \
	  --json $(BENCH_DIR)/ch2-step50.json
	if [ ! -x $(BENCH_BASELINE_DIR)/build/segcast ]; then \
	  rm -rf $(BENCH_BASELINE_DIR) && mkdir -p $(BENCH_BASELINE_DIR) && \
	  git archive $(BENCH_BASELINE) | tar -x -C $(BENCH_BASELINE_DIR) && \
	  $(MAKE) -C $(BENCH_BASELINE_DIR) build/.deps-ok build/segcast >/dev/null || \
	  echo "bench: cannot build the baseline $(BENCH_BASELINE): no paired rows"; fi
	if [ -x $(BENCH_BASELINE_DIR)/build/segcast ]; then \
	  $(PYTHON) tools/bench/paired.py --bench $(B)/segcast-bench \
	    --baseline $(BENCH_BASELINE_DIR)/build/segcast --baseline-name $(BENCH_BASELINE) \
	    --threads $(BENCH_THREADS) --repeat $(BENCH_REPEAT) --cache-dir $(B)/bench-cache \
	    --json $(BENCH_DIR)/paired.json; fi
	$(BENCH_RUN) --scene ch2-anterior --backend opencl --method trc,src,src-fixed \
	  --json $(BENCH_DIR)/ch2-opencl.json || echo "bench: no OpenCL figures in this run"
	$(BENCH_RUN) --scene shepp-logan-256,marschner-lobb-128,noise-256,ch2better-anterior \
	  --method trc,src --save-images $(BENCH_DIR) --json $(BENCH_DIR)/scenes.json
	$(BENCH_RUN) --scene ch2-anterior,shepp-logan-256,marschner-lobb-128,noise-256 \
	  --method tolerance --tolerance 0.03125,8bit,0.00048828125 --json $(BENCH_DIR)/tolerance.json
	if $(BENCH_VENV)/bin/python -c 'import vtk, numpy' 2>/dev/null; then \
	  $(BENCH_VENV)/bin/python tools/bench/vtk_bench.py --threads $(BENCH_THREADS) \
	    --repeat $(BENCH_REPEAT) --segcast-json $(BENCH_DIR)/ch2-isa.json \
	    --bench $(B)/segcast-bench --cache-dir $(B)/bench-cache \
	    --json $(BENCH_DIR)/vtk.json --out-dir $(BENCH_DIR) || echo "bench: the VTK comparison failed"; \
	  $(BENCH_VENV)/bin/python tools/bench/vtk_bench.py --shade --threads $(BENCH_THREADS) \
	    --segcast $(B)/segcast --json $(BENCH_DIR)/vtk-shade.json --out-dir $(BENCH_DIR) || \
	    echo "bench: the shaded VTK comparison failed"; \
	else echo "bench: no VTK in $(BENCH_VENV) (tools/bench/setup-bench.sh): VTK row not run"; fi
	$(PYTHON) tools/bench/make_table.py --json $(BENCH_DIR)/bench.json --md $(BENCH_DIR)/bench.md \
	  $(BENCH_JSON)
