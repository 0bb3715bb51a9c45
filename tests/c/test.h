/* A small test runner: each REL_TEST is its own ctest case, run as `rel_tests SUITE.NAME`.
 * CMake finds the names by scanning the sources for REL_TEST(suite, name). */
#ifndef REL_TEST_H
#define REL_TEST_H

#include <math.h>
#include <stdio.h>

typedef struct rel_test_state {
    int failures;
    const char *name;
} rel_test_state;

typedef void (*rel_test_fn)(rel_test_state *ts);
void rel_test_register(const char *name, rel_test_fn fn);

#define REL_TEST(suite, name)                                                                    \
    static void test_##suite##_##name(rel_test_state *ts);                                       \
    __attribute__((constructor)) static void register_##suite##_##name(void)                     \
    {                                                                                            \
        rel_test_register(#suite "." #name, test_##suite##_##name);                              \
    }                                                                                            \
    static void test_##suite##_##name(rel_test_state *ts)

/* Records a failure with its location; the test goes on so one run shows every failure. */
#define CHECK(cond)                                                                              \
    do {                                                                                         \
        if (!(cond)) {                                                                           \
            fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond);             \
            ts->failures++;                                                                      \
        }                                                                                        \
    } while (0)

/* |a - b| <= tol, with both values printed on failure. NaN always fails. */
#define CHECK_NEAR(a, b, tol)                                                                    \
    do {                                                                                         \
        double a_ = (double)(a), b_ = (double)(b), t_ = (double)(tol);                           \
        if (!(fabs(a_ - b_) <= t_)) {                                                            \
            fprintf(stderr, "%s:%d: |%s - %s| = |%.17g - %.17g| = %.3g > %.3g\n", __FILE__,     \
                    __LINE__, #a, #b, a_, b_, fabs(a_ - b_), t_);                                \
            ts->failures++;                                                                      \
        }                                                                                        \
    } while (0)

/* Relative closeness: |a - b| <= rel * |b|. */
#define CHECK_REL(a, b, rel) CHECK_NEAR(a, b, (rel) * fabs((double)(b)))

#endif
