/*
 * progress.c -- the progress bar of `segcast render` on stderr.
 *
 * Automatic (neither --progress nor --no-progress): only on a terminal,
 * and only for a render expected to take over a second: once a quarter
 * second has passed and elapsed / fraction done exceeds a second, or once
 * a second has passed at all.  A short render therefore never draws, and a
 * long one shows within a second.  Redrawn at most every 100 ms; erased
 * when done, so what follows starts on a clean line.  --progress draws on
 * any stderr (ending with a newline where it cannot erase).
 */
#include "cli.h"

#include <time.h>
#include <unistd.h>

#define BAR_WIDTH 30

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void cli_progress_init(cli_progress *p, int mode, unsigned long long frames)
{
    p->mode = mode;
    p->terminal = isatty(2);
    p->shown = 0;
    p->start = now_seconds();
    p->last_draw = -1.0;
    p->frames = frames ? frames : 1;
    p->frame = 0;
    p->fraction = 0.0;
}

static int wanted(const cli_progress *p, double elapsed, double overall)
{
    if (p->mode > 0) return 1;
    if (p->mode < 0 || !p->terminal) return 0;
    if (elapsed >= 1.0) return 1;
    return elapsed >= 0.25 && overall > 0.0 && elapsed / overall > 1.0;
}

static void draw(cli_progress *p, double overall)
{
    int filled = (int)(overall * BAR_WIDTH + 1e-9);
    if (filled > BAR_WIDTH) filled = BAR_WIDTH;
    char bar[BAR_WIDTH + 1];
    for (int i = 0; i < BAR_WIDTH; i++) bar[i] = i < filled ? '#' : '-';
    bar[BAR_WIDTH] = '\0';
    if (p->frames > 1)
        fprintf(stderr, "\r[%s] %3d%% frame %llu/%llu", bar, (int)(overall * 100),
                p->frame + 1 > p->frames ? p->frames : p->frame + 1, p->frames);
    else
        fprintf(stderr, "\r[%s] %3d%%", bar, (int)(overall * 100));
    fflush(stderr);
    p->shown = 1;
}

void cli_progress_update(cli_progress *p, double fraction)
{
    if (p->mode < 0) return;
    if (!(fraction >= 0.0)) fraction = 0.0;
    if (fraction > 1.0) fraction = 1.0;
    p->fraction = fraction;
    double overall = ((double)p->frame + fraction) / (double)p->frames;
    double t = now_seconds(), elapsed = t - p->start;
    if (!p->shown && !wanted(p, elapsed, overall)) return;
    if (p->last_draw >= 0.0 && t - p->last_draw < 0.1 && overall < 1.0) return;
    p->last_draw = t;
    draw(p, overall);
}

void cli_progress_next_frame(cli_progress *p)
{
    p->frame++;
    cli_progress_update(p, 0.0);
}

void cli_progress_clear(cli_progress *p)
{
    if (!p->shown) return;
    if (p->terminal) fputs("\r\033[K", stderr);
    else fputc('\n', stderr);
    fflush(stderr);
    p->shown = 0;
    p->last_draw = -1.0;
}
