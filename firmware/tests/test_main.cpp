/** @file test_main.cpp  @brief Runs every registered TEST. */
#include "testlib.h"

#include <cstdlib>

static TestReg *g_head = 0, *g_tail = 0;
static int g_current_failed = 0;
int g_test_argc = 0;
char **g_test_argv = 0;

TestReg::TestReg(const char *n, TestFn f) : name(n), fn(f), next(0)
{
    if (g_tail) g_tail->next = this; else g_head = this;
    g_tail = this;
}

void test_fail(const char *file, int line, const char *what)
{
    if (g_current_failed < 5) std::printf("    %s:%d: CHECK failed: %s\n", file, line, what);
    g_current_failed++;
}

int main(int argc, char **argv)
{
    g_test_argc = argc;
    g_test_argv = argv;
    int passed = 0, failed = 0;
    for (TestReg *t = g_head; t; t = t->next) {
        g_current_failed = 0;
        t->fn();
        if (g_current_failed) {
            std::printf("FAIL %s (%d checks)\n", t->name, g_current_failed);
            failed++;
        } else {
            std::printf("ok   %s\n", t->name);
            passed++;
        }
    }
    std::printf("%d passed, %d failed\n", passed, failed);
    return failed ? EXIT_FAILURE : EXIT_SUCCESS;
}
