/**
 * @file test_vectors.cpp
 * @brief Control-law and estimator parity with the float64 Python reference
 *        (vectors.json from gen_vectors.py, argv[2] of the runner).
 *
 * Tolerances (style habit 4): u and volts within relative 1e-5 of the size
 * of the terms that were summed (float32 rounding of each term, about 6e-8,
 * times the few operations), PWM within one count (a value near x.5 may
 * round either way), thd_hat within 1 mrad/s (the telemetry unit).
 */
#include "testlib.h"
#include "minijson.h"

#include "../rwp/src/config.h"
#include "../rwp/src/control.h"
#include "../rwp/src/estimator.h"

#include <cstdlib>
#include <string>

namespace {
bool load(Json *j)
{
    if (g_test_argc < 3) {
        test_fail(__FILE__, __LINE__, "usage: run_tests golden_frames.json vectors.json");
        return false;
    }
    std::string err;
    if (!json_load(g_test_argv[2], j, &err)) {
        test_fail(__FILE__, __LINE__, err.c_str());
        return false;
    }
    return true;
}
float F(const Json &o, const char *k) { return (float)o[k].num; }
}  // namespace

TEST(vectors_use_the_firmware_constants)
{
    Json j;
    if (!load(&j)) return;
    RigConfig c;
    rig_default_config(&c);
    const Json &p = j["params"];
    CHECK(F(p, "G") == c.ctrl.G);
    CHECK(F(p, "I_eq") == c.ctrl.I_eq);
    CHECK(F(p, "J1") == c.ctrl.J1);
    CHECK(F(p, "J2") == c.ctrl.J2);
    CHECK(F(p, "Cv") == c.ctrl.Cv);
    CHECK(F(p, "Cc") == c.ctrl.Cc);
    CHECK(F(p, "Ra") == c.ctrl.Ra);
    CHECK(F(p, "Kt") == c.ctrl.Kt);
    CHECK(F(p, "Ts") == c.ctrl.Ts);
    CHECK(F(p, "v_limit") == c.ctrl.v_limit);
    CHECK(F(p, "v_full_scale") == c.ctrl.v_full_scale);
    CHECK(F(p, "integ_max") == c.ctrl.integ_max);
    CHECK(F(p, "Kg0") == c.est.Kg[0]);
    CHECK(F(p, "Kg1") == c.est.Kg[1]);
    CHECK(F(p, "Kg2") == c.est.Kg[2]);
}

TEST(control_law_parity_with_python_reference)
{
    Json j;
    if (!load(&j)) return;
    RigConfig c;
    rig_default_config(&c);
    const Json &v = j["vectors"];
    CHECK(v.size() >= 100);
    int pwm_off_by_one = 0;
    for (size_t i = 0; i < v.size(); i++) {
        const Json &in = v[i]["in"], &out = v[i]["out"];
        LawConfig l;
        l.law = (uint8_t)in["law"].num;
        l.alloc = (uint8_t)in["alloc"].num;
        l.weight = F(in, "weight");
        l.g[0] = F(in, "g0");
        l.g[1] = F(in, "g1");
        l.g[2] = F(in, "g2");
        l.g[3] = F(in, "g3");
        CtrlState s;
        s.integ = F(in, "integ");
        const float theta = adc_to_theta((uint16_t)in["adc"].num, F(in, "upright_counts"),
                                         F(in, "rad_per_count"));
        CtrlOut o;
        ctrl_step(&c.ctrl, &l, theta, F(in, "thd_hat"), &s, &o);
        const double rel = 1e-5;
        CHECK_NEAR(theta, out["theta"].num, rel * std::fabs(out["theta"].num) + 1e-9);
        CHECK_NEAR(o.u, out["u"].num, rel * out["u_scale"].num + 1e-12);
        CHECK_NEAR(s.integ, out["integ"].num, rel * (std::fabs(out["integ"].num) + c.ctrl.Ts) + 1e-12);
        CHECK_NEAR(o.V1, out["V1"].num, rel * out["V1_scale"].num + 1e-9);
        CHECK_NEAR(o.V2, out["V2"].num, rel * out["V2_scale"].num + 1e-9);
        CHECK(std::abs(o.pwm1 - (int)out["pwm1"].num) <= 1);
        CHECK(std::abs(o.pwm2 - (int)out["pwm2"].num) <= 1);
        pwm_off_by_one += (o.pwm1 != (int)out["pwm1"].num) + (o.pwm2 != (int)out["pwm2"].num);
    }
    CHECK(pwm_off_by_one <= 2);  // a rounding tie can differ, not a habit
}

TEST(estimator_parity_with_python_reference)
{
    Json j;
    if (!load(&j)) return;
    RigConfig c;
    rig_default_config(&c);
    const Json &seqs = j["estimator"];
    CHECK(seqs.size() >= 1);
    for (size_t k = 0; k < seqs.size(); k++) {
        const Json &s = seqs[k];
        const float up = F(s, "upright_counts"), rpc = F(s, "rad_per_count");
        const Json &adc = s["adc"], &ref = s["thd_hat"];
        Estimator e;
        est_init(&e, adc_to_theta((uint16_t)adc[0].num, up, rpc));
        for (size_t i = 0; i < adc.size(); i++) {
            est_step(&e, &c.est, adc_to_theta((uint16_t)adc[i].num, up, rpc), 0.0f);
            CHECK_NEAR(e.x[1], ref[i].num, 1e-3);
        }
    }
}
