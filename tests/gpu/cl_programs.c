/*
 * cl_programs -- prints what lib/opencl.c compiles, so that the nvptx check
 * (check_nvptx.sh) compiles exactly that and cannot drift from it:
 *   source NAME        a kernel file, in program order (read from cl/ or
 *                      $SEGCAST_CL_DIR, as the library reads it)
 *   kernel NAME pixel  a kernel; "pixel" for the per-pixel kernels that GPUs
 *                      run, "packet" for the CPU devices' kernels
 *   options OPTIONS    one clBuildProgram option set
 * One item per line, fields separated by one tab.
 */
#include "internal.h"

#include <stdio.h>

int main(void)
{
    const char *name;
    for (unsigned i = 0; (name = sc_opencl_source_name(i)) != NULL; i++)
        printf("source\t%s\n", name);
    int per_pixel = 0;
    for (unsigned i = 0; (name = sc_opencl_kernel_name(i, &per_pixel)) != NULL; i++)
        printf("kernel\t%s\t%s\n", name, per_pixel ? "pixel" : "packet");
    char options[1024];
    for (unsigned i = 0; sc_opencl_program_options(i, options, sizeof options); i++)
        printf("options\t%s\n", options);
    return fflush(stdout) == 0 ? 0 : 1;
}
