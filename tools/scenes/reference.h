/*
 * reference.h -- the reference image of a standard scene (docs/scenes.md,
 * "Error metrics"): TRC at step 1/16 voxel on the scalar oracle, exact,
 * computed once per scene, size and library version and cached on disk as
 * a float32 NRRD keyed by all of them.  Shared by `segcast demo` and
 * segcast-bench; two processes may share a cache.
 */
#ifndef SEGCAST_REFERENCE_H
#define SEGCAST_REFERENCE_H

#include "scenes.h"

/* The cache of a checkout (run from its root, as make does). */
#define REFERENCE_DEFAULT_CACHE_DIR "build/bench-cache"

typedef struct reference {
    float *rgba;        /* 4 * width * height, or NULL when not computed */
    int valid;          /* computed or read (rgba may be freed since) */
    char path[4096];    /* the cache file ("" without a cache) */
    int from_cache;
    int cache_unwritable; /* computed, but the cache could not be written */
    double render_ms;   /* the time it took to compute (0 from the cache) */
} reference;

/* REFERENCE_DEFAULT_CACHE_DIR where a build/ folder already is, else NULL:
 * run from elsewhere, no cache litters the current directory. */
const char *reference_default_cache_dir(void);

/* The scene's reference, from cache_dir when it holds it (cache_dir NULL:
 * no cache), else rendered on `threads` threads and stored there (a cache
 * that cannot be written is not an error: see cache_unwritable).  0, or -1
 * with "WHAT: why" in err.  reference_free after. */
int reference_get(segcast_context *ctx, const scene *sc, uint32_t threads,
                  const char *cache_dir, reference *ref, char *err, size_t errsize);
void reference_free(reference *ref);

/* mkdir -p; 0 when the directory exists afterwards. */
int reference_make_dirs(const char *path);

#endif /* SEGCAST_REFERENCE_H */
