/* The test runner's entry point: `rel_tests NAME` runs one test, `rel_tests --list` lists them,
 * `rel_tests` alone runs all. Exit status 0 only if every test run passed. */
#include "test.h"

#include <stdlib.h>
#include <string.h>

enum { MAX_TESTS = 512 };

static struct {
    const char *name;
    rel_test_fn fn;
} registry[MAX_TESTS];
static int registry_count;

void rel_test_register(const char *name, rel_test_fn fn)
{
    if (registry_count < MAX_TESTS) {
        registry[registry_count].name = name;
        registry[registry_count].fn = fn;
        registry_count++;
    }
}

static int run(int i)
{
    rel_test_state ts = {0, registry[i].name};
    registry[i].fn(&ts);
    printf("%s: %s\n", ts.failures ? "FAIL" : "ok", registry[i].name);
    return ts.failures == 0;
}

int main(int argc, char **argv)
{
    if (argc > 1 && strcmp(argv[1], "--list") == 0) {
        for (int i = 0; i < registry_count; i++)
            printf("%s\n", registry[i].name);
        return 0;
    }
    int passed = 0, failed = 0;
    for (int i = 0; i < registry_count; i++) {
        int selected = argc < 2;
        for (int a = 1; a < argc; a++)
            if (strcmp(argv[a], registry[i].name) == 0)
                selected = 1;
        if (!selected)
            continue;
        if (run(i))
            passed++;
        else
            failed++;
    }
    if (passed + failed == 0) {
        fprintf(stderr, "no test matched\n");
        return 2;
    }
    printf("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
