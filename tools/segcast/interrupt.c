/*
 * interrupt.c -- SIGINT and SIGTERM: no temporary file outlives the
 * process, and a render in progress is cancelled rather than killed.
 *
 * The temporary files of unpublished output are registered here.  Outside
 * a cancellable section the handler removes them and dies of the signal
 * at once (unlink, sigaction and raise are async-signal-safe), so the shell
 * sees the usual 130 or 143.  Inside one (a render whose progress callback
 * polls cli_interrupted) the handler only records the signal: the library
 * stops at the next tile, the caller frees what it holds and removes its
 * files on the ordinary path, then calls cli_interrupt_die.
 */
#include "cli.h"

#include <signal.h>
#include <string.h>
#include <unistd.h>

/* A render and a turntable hold one temporary file at a time; phantom one. */
#define MAX_TEMPS 4
#define TEMP_PATH_MAX 4096

static char temp_path[MAX_TEMPS][TEMP_PATH_MAX];
static volatile sig_atomic_t temp_used[MAX_TEMPS];
static volatile sig_atomic_t pending;    /* the signal received, 0 if none */
static volatile sig_atomic_t deferring;  /* inside a cancellable section */

static void remove_temps(void)
{
    for (int i = 0; i < MAX_TEMPS; i++)
        if (temp_used[i]) {
            unlink(temp_path[i]);
            temp_used[i] = 0;
        }
}

static void die_of(int sig)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = SIG_DFL;
    sigemptyset(&sa.sa_mask);
    sigaction(sig, &sa, NULL);
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, sig);
    sigprocmask(SIG_UNBLOCK, &set, NULL);
    raise(sig);
    _exit(128 + sig); /* not reached: the default action ends the process */
}

static void on_signal(int sig)
{
    /* A second signal while the render winds down: the user means it. */
    int again = pending != 0;
    pending = sig;
    if (deferring && !again) return;
    remove_temps();
    die_of(sig);
}

void cli_interrupt_install(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaddset(&sa.sa_mask, SIGINT);
    sigaddset(&sa.sa_mask, SIGTERM);
    const int sigs[2] = {SIGINT, SIGTERM};
    for (int i = 0; i < 2; i++) {
        struct sigaction old;
        /* A signal ignored by whoever started us (nohup, a shell's `&`
         * without job control) stays ignored. */
        if (sigaction(sigs[i], NULL, &old) == 0 && old.sa_handler == SIG_IGN) continue;
        sigaction(sigs[i], &sa, NULL);
    }
}

void cli_interrupt_block(sigset_t *saved)
{
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    sigprocmask(SIG_BLOCK, &set, saved);
}

void cli_interrupt_unblock(const sigset_t *saved)
{
    sigprocmask(SIG_SETMASK, saved, NULL);
}

int cli_temp_register(const char *path)
{
    if (strlen(path) >= TEMP_PATH_MAX) return -1;
    sigset_t saved;
    cli_interrupt_block(&saved);
    int slot = -1;
    for (int i = 0; i < MAX_TEMPS && slot < 0; i++)
        if (!temp_used[i]) slot = i;
    if (slot >= 0) {
        strcpy(temp_path[slot], path);
        temp_used[slot] = 1;
    }
    cli_interrupt_unblock(&saved);
    return slot;
}

void cli_temp_forget(int slot)
{
    if (slot < 0 || slot >= MAX_TEMPS) return;
    sigset_t saved;
    cli_interrupt_block(&saved);
    temp_used[slot] = 0;
    cli_interrupt_unblock(&saved);
}

void cli_interrupt_defer(int on) { deferring = on ? 1 : 0; }

int cli_interrupted(void) { return pending; }

void cli_interrupt_die(void)
{
    int sig = pending;
    if (!sig) return;
    remove_temps();
    die_of(sig);
}
