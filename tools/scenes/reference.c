/*
 * reference.c -- the cached reference image of a standard scene
 * (reference.h).
 *
 * The cache file is a NRRD whose header is the key: a file whose header is
 * not byte for byte the one this build writes (another scene, size, step,
 * view or library version) is not used.  Files are written beside their
 * final name and renamed, so that a reader never sees a partial one.
 */
#include "reference.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

const char *reference_default_cache_dir(void)
{
    struct stat st;
    return stat("build", &st) == 0 && S_ISDIR(st.st_mode) ? REFERENCE_DEFAULT_CACHE_DIR : NULL;
}

int reference_make_dirs(const char *path)
{
    char buf[4096];
    if (strlen(path) >= sizeof buf) return -1;
    strcpy(buf, path);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST) return -1;
        *p = '/';
    }
    if (mkdir(buf, 0777) != 0 && errno != EEXIST) return -1;
    struct stat st;
    return stat(buf, &st) == 0 && S_ISDIR(st.st_mode) ? 0 : -1;
}

/* The NRRD header of a cached reference: a float32 4 x W x H image with the
 * key that must match for the cache to be used.  Word for word what `segcast
 * bench` wrote, so that caches made before segcast-bench stay valid. */
static void reference_header(const scene *sc, char *buf, size_t size)
{
    const uint16_t probe = 1;
    const char *endian = *(const uint8_t *)&probe ? "little" : "big";
    snprintf(buf, size,
             "NRRD0004\n"
             "# segcast bench reference: TRC, premultiplied RGBA float32\n"
             "type: float\ndimension: 3\nsizes: 4 %u %u\nendian: %s\nencoding: raw\n"
             "segcast_scene:=%s\nsegcast_version:=%s\nsegcast_method:=trc\n"
             "segcast_step:=%.17g\nsegcast_view_height:=%.17g\n\n",
             sc->width, sc->height, endian, sc->def->name, segcast_version(),
             SCENE_STEP_REFERENCE, sc->view_height);
}

static int reference_load(const char *path, const char *header, float *rgba, size_t floats)
{
    FILE *f = fopen(path, "rb");
    if (!f) return -1;
    size_t hlen = strlen(header);
    char *got = malloc(hlen + 1);
    int ok = got && fread(got, 1, hlen, f) == hlen && memcmp(got, header, hlen) == 0 &&
             fread(rgba, sizeof(float), floats, f) == floats && fgetc(f) == EOF;
    free(got);
    fclose(f);
    return ok ? 0 : -1;
}

static int reference_store(const char *path, const char *header, const float *rgba,
                           size_t floats)
{
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    FILE *f = fopen(tmp, "wb");
    if (!f) return -1;
    int ok = fwrite(header, 1, strlen(header), f) == strlen(header) &&
             fwrite(rgba, sizeof(float), floats, f) == floats;
    ok = fclose(f) == 0 && ok;
    if (ok && rename(tmp, path) == 0) return 0;
    unlink(tmp);
    return -1;
}

int reference_get(segcast_context *ctx, const scene *sc, uint32_t threads,
                  const char *cache_dir, reference *ref, char *err, size_t errsize)
{
    size_t floats = (size_t)4 * sc->width * sc->height;
    memset(ref, 0, sizeof *ref);
    ref->rgba = malloc(floats * sizeof(float));
    if (!ref->rgba) {
        snprintf(err, errsize, "%s: out of memory for the reference image", sc->def->name);
        return -1;
    }
    char header[1024];
    reference_header(sc, header, sizeof header);
    if (cache_dir) {
        snprintf(ref->path, sizeof ref->path, "%s/%s-%ux%u-trc-step%g-v%s.nrrd",
                 cache_dir, sc->def->name, sc->width, sc->height,
                 SCENE_STEP_REFERENCE, segcast_version());
        if (reference_load(ref->path, header, ref->rgba, floats) == 0) {
            ref->from_cache = ref->valid = 1;
            return 0;
        }
    }
    segcast_settings set;
    scene_settings_default(&set);
    set.method = SEGCAST_TRC;
    set.step = SCENE_STEP_REFERENCE;
    /* The oracle: exact (no early termination), double positions and
     * accumulators (segcast.h, "Numerics"). */
    set.early_stop = 1.0;
    set.isa = SEGCAST_ISA_SCALAR;
    set.threads = threads;
    segcast_stats stats = SEGCAST_STATS_INIT;
    double t0 = scene_clock_ms();
    segcast_status st = segcast_render(ctx, sc->volume, sc->tf, sc->camera, &set,
                                       sc->width, sc->height, ref->rgba, floats, &stats);
    ref->render_ms = scene_clock_ms() - t0;
    if (st != SEGCAST_OK) {
        snprintf(err, errsize, "%s: reference: %s", sc->def->name, segcast_last_error(ctx));
        reference_free(ref);
        return -1;
    }
    ref->valid = 1;
    if (cache_dir && (reference_make_dirs(cache_dir) != 0 ||
                      reference_store(ref->path, header, ref->rgba, floats) != 0)) {
        /* Not fatal: the figures are right, the next run just recomputes. */
        ref->cache_unwritable = 1;
    }
    return 0;
}

void reference_free(reference *ref)
{
    free(ref->rgba);
    ref->rgba = NULL;
}
