# GPU readiness without a GPU (issue 20), included by the Makefile:
#   make check-nvptx     the kernels compiled for NVIDIA GPUs (nvptx64) with
#                        every option set the library builds, with register
#                        and local-memory use (tests/gpu/check_nvptx.sh)
#   make gpu-bench       tools/gpu-bench.sh: the one-call GPU benchmark
#   make gpu-bench-debs  downloads the Debian packages it installs offline
#                        into $(B)/gpu-bench-debs (for machines without a
#                        network: docs/gpu.md)

# What lib/opencl.c compiles (sources, kernels, option sets), printed from
# the library itself so that the check cannot drift from it.
$(B)/tests/gpu/cl_programs: tests/gpu/cl_programs.c lib/internal.h include/segcast.h \
  $(B)/libsegcast.a
	@mkdir -p $(@D)
	$(CC) $(CPPFLAGS) $(CFLAGS) $(LDFLAGS) $< $(B)/libsegcast.a -o $@ $(LDLIBS_LIB)
tests: $(B)/tests/gpu/cl_programs

check-nvptx: $(B)/tests/gpu/cl_programs
	B=$(B) sh tests/gpu/check_nvptx.sh

gpu-bench:
	sh tools/gpu-bench.sh
gpu-bench-debs:
	sh tools/gpu-bench.sh --download-debs $(B)/gpu-bench-debs

.PHONY: check-nvptx gpu-bench gpu-bench-debs
