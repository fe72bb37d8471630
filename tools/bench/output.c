/*
 * output.c -- segcast-bench's markdown table (stdout, a row per result as
 * it comes) and JSON (every figure; the keys `segcast bench` wrote, which
 * tools/bench/make_table.py, paired.py, vtk_bench.py and tools/gpu-bench.sh
 * read).
 */
#include "bench.h"
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

/* The early termination of a configuration: "ERT exact" (early_stop 1) or
 * "ERT A"; nothing for the sampling benchmark and the projections, which do
 * not terminate. */
static void config_termination(const bench_config *c, char *buf, size_t size)
{
    if (c->method == BENCH_SAMPLE || c->settings.blend != SEGCAST_BLEND_COMPOSITE) buf[0] = '\0';
    else if (c->settings.early_stop >= 1.0) snprintf(buf, size, " ERT exact");
    else snprintf(buf, size, " ERT %.9g", c->settings.early_stop);
}

/* What --shade, --blend, --back-to-front and --no-skip change, appended to the
 * parameters column (nothing for the defaults, so the old rows read as before). */
static void config_modes(const bench_config *c, char *buf, size_t size)
{
    const segcast_settings *s = &c->settings;
    int n = 0;
    buf[0] = '\0';
    if (s->shade)
        n += snprintf(buf + n, size - (size_t)n, " shaded %g/%g/%g/%g", s->ambient, s->diffuse,
                      s->specular, s->specular_power);
    if (s->blend != SEGCAST_BLEND_COMPOSITE && (size_t)n < size)
        n += snprintf(buf + n, size - (size_t)n, " %s", bench_blend_name(s->blend));
    if (s->back_to_front && (size_t)n < size)
        n += snprintf(buf + n, size - (size_t)n, " back-to-front");
    if (!s->empty_space_skipping && (size_t)n < size)
        snprintf(buf + n, size - (size_t)n, " no-skip");
}

static void config_parameters(const bench_config *c, char *buf, size_t size)
{
    const segcast_settings *s = &c->settings;
    char ert[128], modes[80];
    config_termination(c, ert, 48);
    config_modes(c, modes, sizeof modes);
    strncat(ert, modes, sizeof ert - strlen(ert) - 1);
    switch (c->method) {
    case BENCH_TOLERANCE:
        snprintf(buf, size, "tolerance %.6g%s", s->tolerance, modes);
        break;
    case BENCH_SRC:
        snprintf(buf, size, "step %g S=%g M=%u%s", s->step, s->similarity, s->max_length, ert);
        break;
    case BENCH_SRC_FIXED:
        snprintf(buf, size, "step %g n=%u%s", s->step, s->fixed_length, ert);
        break;
    default:
        snprintf(buf, size, "step %g%s", s->step, ert);
        break;
    }
}

/* The backend column: the ISA used on the CPU, the device (without its
 * platform, which the JSON keeps) for OpenCL. */
static void result_engine(const bench_result *r, char *buf, size_t size)
{
    if (r->stats.backend == SEGCAST_BACKEND_OPENCL) {
        const char *device = strrchr(r->stats.device, ':');
        device = device ? device + 1 : r->stats.device;
        while (*device == ' ') device++;
        snprintf(buf, size, "opencl %.40s", device);
    } else
        snprintf(buf, size, "cpu %s", segcast_isa_name(r->stats.isa));
}

static double result_msamples_per_s(const bench_result *r)
{
    return r->times.median_ms > 0.0
        ? (double)r->stats.samples / (r->times.median_ms * 1e3) : 0.0;
}

/* The frame time per pixel's ray (setup, empty space and samples). */
static double result_ns_per_ray(const bench_result *r)
{
    return r->stats.rays ? r->times.median_ms * 1e6 / (double)r->stats.rays : 0.0;
}

void bench_table_header(void)
{
    printf("| scene | size | method | parameters | backend | threads | median ms | min-max ms "
           "| setup ms | Msamples/s | ns/ray | samples | TF lookups | composites | PSNR dB | RMSE "
           "| max error |\n");
    printf("|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
}

void bench_table_row(const bench_result *r)
{
    char params[200], engine[200], err[96];
    config_parameters(&r->config, params, sizeof params);
    result_engine(r, engine, sizeof engine);
    if (!r->have_error) snprintf(err, sizeof err, "- | - | -");
    else if (isinf(r->psnr)) snprintf(err, sizeof err, "inf | 0 | 0");
    else snprintf(err, sizeof err, "%.2f | %.5f | %.4f", r->psnr, r->rmse, r->max_error);
    char threads[16] = "-"; /* OpenCL: the device's own */
    if (r->stats.backend == SEGCAST_BACKEND_CPU)
        snprintf(threads, sizeof threads, "%u", r->stats.threads);
    printf("| %s | %ux%u | %s | %s | %s | %s | %.2f | %.2f-%.2f | %.3f | %.1f | %.1f | %llu "
           "| %llu | %llu | %s |\n",
           r->sc->def->name, r->sc->width, r->sc->height,
           bench_method_names[r->config.method], params, engine, threads,
           r->times.median_ms, r->times.min_ms, r->times.max_ms, r->times.setup_ms,
           result_msamples_per_s(r), result_ns_per_ray(r),
           (unsigned long long)r->stats.samples, (unsigned long long)r->stats.tf_lookups,
           (unsigned long long)r->stats.composites, err);
    fflush(stdout);
}

/* JSON has no Infinity: an exact match (PSNR infinite) is written null. */
static void json_number(FILE *f, double v)
{
    if (isfinite(v)) fprintf(f, "%.6g", v);
    else fputs("null", f);
}

static void json_error(FILE *f, const char *key, int have, double v)
{
    fprintf(f, "\"%s\": ", key);
    if (have) json_number(f, v);
    else fputs("null", f);
}

static void json_result(FILE *f, const bench_result *r, const reference *ref)
{
    const bench_config *c = &r->config;
    const segcast_settings *s = &c->settings;
    fprintf(f, "    {\"scene\": ");
    cli_json_string(f, r->sc->def->name);
    fprintf(f, ", \"width\": %u, \"height\": %u, \"method\": \"%s\",\n",
            r->sc->width, r->sc->height, bench_method_names[c->method]);
    fprintf(f, "     \"parameters\": {\"step\": %.6g", s->step);
    if (c->method == BENCH_SRC)
        fprintf(f, ", \"S\": %.6g, \"M\": %u", s->similarity, s->max_length);
    if (c->method == BENCH_SRC_FIXED) fprintf(f, ", \"n\": %u", s->fixed_length);
    if (c->method != BENCH_SAMPLE && c->method != BENCH_TOLERANCE)
        fprintf(f, ", \"early_stop\": %.9g", s->early_stop);
    if (c->method == BENCH_TOLERANCE)
        fprintf(f, ", \"tolerance\": %.9g, \"chosen_step\": %.9g, \"termination\": %.9g, "
                   "\"brick_segments\": %llu, \"coarse_segments\": %llu, "
                   "\"estimated_error\": %.6g", s->tolerance, r->stats.step,
                r->stats.termination, (unsigned long long)r->stats.brick_segments,
                (unsigned long long)r->stats.coarse_segments, r->stats.estimated_error);
    fprintf(f, ", \"empty_space_skipping\": %s", s->empty_space_skipping ? "true" : "false");
    fprintf(f, ", \"shade\": %s", s->shade ? "true" : "false");
    if (s->shade)
        fprintf(f, ", \"ambient\": %.9g, \"diffuse\": %.9g, \"specular\": %.9g, "
                   "\"specular_power\": %.9g", s->ambient, s->diffuse, s->specular,
                s->specular_power);
    fprintf(f, ", \"blend\": \"%s\", \"back_to_front\": %s},\n", bench_blend_name(s->blend),
            s->back_to_front ? "true" : "false");
    int opencl = r->stats.backend == SEGCAST_BACKEND_OPENCL;
    fprintf(f, "     \"backend\": \"%s\", \"isa\": ", opencl ? "opencl" : "cpu");
    if (opencl) fputs("null", f);
    else cli_json_string(f, segcast_isa_name(r->stats.isa));
    fprintf(f, ", \"device\": ");
    cli_json_string(f, r->stats.device);
    if (opencl) fputs(", \"threads\": null", f);
    else fprintf(f, ", \"threads\": %u", r->stats.threads);
    fprintf(f, ", \"repeat\": %d,\n", r->times.repeat);
    fprintf(f, "     \"median_ms\": %.4f, \"min_ms\": %.4f, \"max_ms\": %.4f, "
               "\"call_median_ms\": %.4f, \"setup_ms\": %.4f, \"load_ms\": %.4f,\n",
            r->times.median_ms, r->times.min_ms, r->times.max_ms, r->times.call_median_ms,
            r->times.setup_ms, r->sc->load_ms);
    /* The frames in round order: rows of one run pair up round by round. */
    fprintf(f, "     \"round_ms\": [");
    for (int i = 0; i < r->times.repeat; i++)
        fprintf(f, "%s%.4f", i ? ", " : "", r->round_ms[i]);
    fprintf(f, "],\n");
    fprintf(f, "     \"ns_per_ray\": %.4f,\n", result_ns_per_ray(r));
    fprintf(f, "     \"msamples_per_s\": %.4f, \"rays\": %llu, \"samples\": %llu, "
               "\"tf_lookups\": %llu, \"composites\": %llu, \"skipped_samples\": %llu, "
               "\"terminated_rays\": %llu, \"gradient_samples\": %llu,\n     ",
            result_msamples_per_s(r), (unsigned long long)r->stats.rays,
            (unsigned long long)r->stats.samples, (unsigned long long)r->stats.tf_lookups,
            (unsigned long long)r->stats.composites,
            (unsigned long long)r->stats.skipped_samples,
            (unsigned long long)r->stats.terminated_rays,
            (unsigned long long)r->stats.gradient_samples);
    json_error(f, "psnr", r->have_error, r->psnr);
    fputs(", ", f);
    json_error(f, "rmse", r->have_error, r->rmse);
    fputs(", ", f);
    json_error(f, "max_error", r->have_error, r->max_error);
    fprintf(f, ",\n     \"reference\": ");
    if (ref && ref->valid) {
        fprintf(f, "{\"method\": \"trc\", \"step\": %.6g, \"file\": ", SCENE_STEP_REFERENCE);
        cli_json_string(f, ref->path);
        fprintf(f, ", \"cached\": %s, \"render_ms\": %.2f}", ref->from_cache ? "true" : "false",
                ref->render_ms);
    } else {
        fputs("null", f);
    }
    fputs("}", f);
}

int bench_write_json(const char *path, const bench_result *results, int count,
                     const reference *refs, int against_cpu)
{
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    FILE *f = fopen(tmp, "w");
    if (!f) {
        cli_error(path, "%s", strerror(errno));
        return -1;
    }
    fprintf(f, "{\"tool\": \"segcast-bench\", \"segcast_version\": ");
    cli_json_string(f, segcast_version());
    fprintf(f, ", \"timing\": \"median and min-max of repeat renders after one warm-up; "
               "render only (stats.render_ms)\",\n  \"errors_against\": \"%s\",\n"
               "  \"results\": [\n", against_cpu ? "cpu" : "reference");
    for (int i = 0; i < count; i++) {
        const bench_result *r = &results[i];
        json_result(f, r, r->reference >= 0 ? &refs[r->reference] : NULL);
        fputs(i + 1 < count ? ",\n" : "\n", f);
    }
    fputs("  ]\n}\n", f);
    int ok = !ferror(f);
    ok = fclose(f) == 0 && ok;
    if (!ok || rename(tmp, path) != 0) {
        cli_error(path, "cannot write");
        unlink(tmp);
        return -1;
    }
    return 0;
}
