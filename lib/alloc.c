/*
 * alloc.c -- the library's only allocator entry points.
 *
 * Every allocation goes through these wrappers so that a test build can make
 * the n-th allocation fail and check that each failure path returns
 * SEGCAST_ERROR_OUT_OF_MEMORY and leaks nothing.  For now they are plain.
 */
#include "internal.h"

#include <stdint.h>
#include <stdlib.h>

#ifdef SEGCAST_FAULT_INJECTION
/* Test builds only (make check-sanitize compiles the library with
 * -DSEGCAST_FAULT_INJECTION; real builds have none of this).  These two
 * counters are the only mutable globals of such a build; they are atomic
 * because renders allocate from worker threads. */
static long fault_countdown = -1;   /* allocations to let through; < 0: off */
static long live_allocations;       /* made and not yet freed */

long sc_alloc_fail_after(long n)
{
    return __atomic_exchange_n(&fault_countdown, n < 0 ? -1 : n, __ATOMIC_SEQ_CST);
}

long sc_alloc_live(void)
{
    return __atomic_load_n(&live_allocations, __ATOMIC_SEQ_CST);
}

/* Whether this allocation is the armed one: counts the countdown down and
 * disarms after the one failure, so only the n-th allocation fails. */
static int fault_injected(void)
{
    long left = __atomic_load_n(&fault_countdown, __ATOMIC_SEQ_CST);
    while (left >= 0) {
        if (__atomic_compare_exchange_n(&fault_countdown, &left, left - 1, 0,
                                        __ATOMIC_SEQ_CST, __ATOMIC_SEQ_CST))
            return left == 0;
    }
    return 0;
}

static void *counted(void *p)
{
    if (p) __atomic_add_fetch(&live_allocations, 1, __ATOMIC_SEQ_CST);
    return p;
}

#define SC_ALLOC(call) (fault_injected() ? NULL : counted(call))
#define SC_COUNT_FREE(p) \
    ((p) ? (void)__atomic_sub_fetch(&live_allocations, 1, __ATOMIC_SEQ_CST) : (void)0)
#else
#define SC_ALLOC(call) (call)
#define SC_COUNT_FREE(p) ((void)0)
#endif

void *sc_malloc(size_t size)
{
    /* malloc(0) may return NULL or a unique pointer; ask for one byte so
     * that NULL always means "out of memory" to the callers. */
    return SC_ALLOC(malloc(size ? size : 1));
}

void *sc_calloc(size_t count, size_t size)
{
    if (size != 0 && count > SIZE_MAX / size) return NULL;
    if (count == 0 || size == 0) return SC_ALLOC(calloc(1, 1));
    return SC_ALLOC(calloc(count, size));
}

void *sc_malloc_array(size_t count, size_t size)
{
    if (size != 0 && count > SIZE_MAX / size) return NULL;
    return sc_malloc(count * size);
}

void sc_free(void *p)
{
    SC_COUNT_FREE(p);
    free(p);
}
