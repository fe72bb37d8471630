/*
 * context.c -- version, status names, contexts and their error messages,
 * the monotonic clock and object ids.
 */
#include "internal.h"

#include <stdio.h>
#include <string.h>
#include <time.h>

const char *segcast_version(void)
{
    return SEGCAST_VERSION_STRING;
}

unsigned segcast_version_number(void)
{
    return SEGCAST_VERSION_NUMBER;
}

const char *segcast_status_name(segcast_status status)
{
    switch (status) {
    case SEGCAST_OK: return "SEGCAST_OK";
    case SEGCAST_ERROR_NULL_ARGUMENT: return "SEGCAST_ERROR_NULL_ARGUMENT";
    case SEGCAST_ERROR_INVALID_ARGUMENT: return "SEGCAST_ERROR_INVALID_ARGUMENT";
    case SEGCAST_ERROR_LIMIT: return "SEGCAST_ERROR_LIMIT";
    case SEGCAST_ERROR_OUT_OF_MEMORY: return "SEGCAST_ERROR_OUT_OF_MEMORY";
    case SEGCAST_ERROR_UNSUPPORTED: return "SEGCAST_ERROR_UNSUPPORTED";
    case SEGCAST_ERROR_BACKEND: return "SEGCAST_ERROR_BACKEND";
    case SEGCAST_ERROR_THREAD: return "SEGCAST_ERROR_THREAD";
    case SEGCAST_ERROR_NOT_FOUND: return "SEGCAST_ERROR_NOT_FOUND";
    case SEGCAST_ERROR_CANCELLED: return "SEGCAST_ERROR_CANCELLED";
    }
    /* Not a status: callers may pass any integer through the enum. */
    return "SEGCAST_ERROR_UNKNOWN";
}

segcast_status segcast_context_create(segcast_context **out)
{
    if (!out) return SEGCAST_ERROR_NULL_ARGUMENT; /* no context to report in */
    *out = NULL;
    segcast_context *ctx = sc_calloc(1, sizeof *ctx);
    if (!ctx) return SEGCAST_ERROR_OUT_OF_MEMORY;
    ctx->message[0] = '\0';
    ctx->opencl = NULL;
    *out = ctx;
    return SEGCAST_OK;
}

void sc_context_release(segcast_context *ctx)
{
    sc_opencl_context_free(ctx->opencl);
    sc_accel_cache_free(ctx->accel_cache);
    sc_tolerance_cache_free(ctx->tol_cache);
    ctx->opencl = NULL;
    ctx->accel_cache = NULL;
    ctx->tol_cache = NULL;
}

void segcast_context_destroy(segcast_context *ctx)
{
    if (!ctx) return;
    sc_context_release(ctx);
    sc_free(ctx);
}

const char *segcast_last_error(const segcast_context *ctx)
{
    if (!ctx) return "segcast_last_error: context is NULL: no message is kept without a context";
    return ctx->message;
}

segcast_status sc_fail(segcast_context *ctx, segcast_status status,
                       const char *fmt, ...)
{
    if (!ctx) return status;
    va_list args;
    va_start(args, fmt);
    int n = vsnprintf(ctx->message, sizeof ctx->message, fmt, args);
    va_end(args);
    /* An encoding error leaves the buffer unspecified; keep a message. */
    if (n < 0) {
        snprintf(ctx->message, sizeof ctx->message, "%s (message formatting failed)",
                 segcast_status_name(status));
    }
    return status;
}

void sc_clear(segcast_context *ctx)
{
    if (ctx) ctx->message[0] = '\0';
}

double sc_now_ms(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) return 0.0;
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}

uint64_t sc_next_id(void)
{
    /* The one process-wide counter the library has: ids only need to be
     * unique, so a relaxed atomic increment is enough. */
    static uint64_t last_id;
    return __atomic_add_fetch(&last_id, 1, __ATOMIC_RELAXED);
}
