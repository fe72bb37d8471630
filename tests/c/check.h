/* check.h -- the C tests' tiny harness.
 *
 * A test is a function; RUN(fn) runs it and counts it passed when none of
 * its CHECKs failed.  A failing CHECK prints the file, line, condition and a
 * formatted reason.  TEST_SUMMARY() prints "N passed, N failed, N skipped" and gives
 * the exit status. */
#ifndef SEGCAST_CHECK_H
#define SEGCAST_CHECK_H

#include <math.h>
#include <stdio.h>

static int check_failures, check_passed, check_failed, check_skipped;

#define CHECK(cond, ...)                                                     \
    do {                                                                     \
        if (!(cond)) {                                                       \
            check_failures++;                                                \
            fprintf(stderr, "  FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                                    \
            fputc('\n', stderr);                                             \
        }                                                                    \
    } while (0)

/* |a - b| <= tol, with both shown on failure. */
#define CHECK_NEAR(a, b, tol, what)                                          \
    do {                                                                     \
        double check_a_ = (double)(a), check_b_ = (double)(b);               \
        CHECK(fabs(check_a_ - check_b_) <= (tol),                            \
              "%s: %.17g vs %.17g (diff %.3g > %.3g)", (what), check_a_,     \
              check_b_, fabs(check_a_ - check_b_), (double)(tol));           \
    } while (0)

#define CHECK_STATUS(expr, want)                                             \
    do {                                                                     \
        segcast_status check_s_ = (expr);                                    \
        CHECK(check_s_ == (want), "got %s, want %s",                         \
              segcast_status_name(check_s_), segcast_status_name(want));     \
    } while (0)

#define RUN(fn)                                                              \
    do {                                                                     \
        int check_before_ = check_failures;                                  \
        fn();                                                                \
        if (check_failures == check_before_) {                               \
            check_passed++;                                                  \
            printf("ok   %s\n", #fn);                                        \
        } else {                                                             \
            check_failed++;                                                  \
            printf("FAIL %s\n", #fn);                                        \
        }                                                                    \
        fflush(stdout);                                                      \
    } while (0)

#define SKIP(fn, why)                                                        \
    do {                                                                     \
        check_skipped++;                                                     \
        printf("skip %s: %s\n", #fn, (why));                                 \
    } while (0)

#define TEST_SUMMARY()                                                       \
    (printf("%d passed, %d failed, %d skipped\n", check_passed, check_failed, \
            check_skipped),                                                  \
     check_failed != 0)

#endif
