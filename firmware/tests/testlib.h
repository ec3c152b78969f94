/**
 * @file testlib.h
 * @brief A minimal test runner: TEST(name) { CHECK(...); }. A test passes
 *        when none of its checks fail. The runner ends with the line
 *        "N passed, N failed" and exits non-zero on any failure.
 */
#ifndef RWP_TESTLIB_H
#define RWP_TESTLIB_H

#include <cmath>
#include <cstdio>

typedef void (*TestFn)();

struct TestReg {
    TestReg(const char *name, TestFn fn);
    const char *name;
    TestFn fn;
    TestReg *next;
};

void test_fail(const char *file, int line, const char *what);
extern int g_test_argc;
extern char **g_test_argv;

#define TEST(name)                                   \
    static void name();                              \
    static TestReg reg_##name(#name, name);          \
    static void name()

#define CHECK(cond)                                              \
    do {                                                         \
        if (!(cond)) test_fail(__FILE__, __LINE__, #cond);       \
    } while (0)

#define CHECK_EQ(a, b)                                                        \
    do {                                                                      \
        const long long va_ = (long long)(a), vb_ = (long long)(b);           \
        if (va_ != vb_) {                                                     \
            char m_[256];                                                     \
            snprintf(m_, sizeof m_, "%s == %s (%lld != %lld)", #a, #b, va_, vb_); \
            test_fail(__FILE__, __LINE__, m_);                                \
        }                                                                     \
    } while (0)

#define CHECK_NEAR(a, b, tol)                                                 \
    do {                                                                      \
        const double va_ = (double)(a), vb_ = (double)(b), t_ = (double)(tol); \
        if (!(std::fabs(va_ - vb_) <= t_)) {                                  \
            char m_[256];                                                     \
            snprintf(m_, sizeof m_, "%s ~ %s (%.9g vs %.9g, tol %.3g)", #a, #b, va_, vb_, t_); \
            test_fail(__FILE__, __LINE__, m_);                                \
        }                                                                     \
    } while (0)

#endif
