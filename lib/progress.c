/*
 * progress.c -- the progress callback of a render (segcast_settings.progress):
 * when it is called, and the cancellation it may ask for.
 *
 * Only the thread that called segcast_render calls it (segcast.h promises
 * so: a binding may then run its interpreter's signal checks inside it), at
 * the start, between its own tiles (bands) when SEGCAST_PROGRESS_INTERVAL_MS
 * has passed, and at the end.  Workers only read the cancelled flag before
 * they take the next tile.
 */
#include "internal.h"

#include <math.h>

void sc_progress_begin(sc_progress *p, const segcast_settings *s)
{
    p->fn = s->progress;
    p->user = s->progress_user;
    p->cancelled = 0;
    p->last_ms = sc_now_ms();
    if (p->fn && p->fn(p->user, 0.0) != 0) p->cancelled = 1;
}

int sc_progress_step(sc_progress *p, uint64_t done, uint64_t total)
{
    if (!p->fn || p->cancelled) return p->cancelled;
    double now = sc_now_ms();
    if (now - p->last_ms < SEGCAST_PROGRESS_INTERVAL_MS) return 0;
    p->last_ms = now;
    /* A fraction short of 1 until the end, which sc_progress_end reports. */
    double fraction = total ? (double)done / (double)total : 0.0;
    if (fraction >= 1.0) fraction = nextafter(1.0, 0.0);
    if (p->fn(p->user, fraction) != 0) __atomic_store_n(&p->cancelled, 1, __ATOMIC_RELAXED);
    return p->cancelled;
}

int sc_progress_end(sc_progress *p)
{
    if (p->fn && !p->cancelled && p->fn(p->user, 1.0) != 0) p->cancelled = 1;
    return p->cancelled;
}

int sc_progress_cancelled(const sc_progress *p)
{
    return __atomic_load_n(&p->cancelled, __ATOMIC_RELAXED);
}
