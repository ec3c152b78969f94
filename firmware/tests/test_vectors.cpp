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

#include <algorithm>
#include <cmath>
#include <cstdio>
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
    CHECK(F(p, "Cq") == c.ctrl.Cq);
    CHECK(c.ctrl.has_cq == (c.ctrl.Cq != 0.0f));
    CHECK(F(p, "Ra") == c.ctrl.Ra);
    CHECK(F(p, "Kt") == c.ctrl.Kt);
    CHECK(F(p, "Ts") == c.ctrl.Ts);
    CHECK(F(p, "v_limit") == c.ctrl.v_limit);
    CHECK(F(p, "v_full_scale") == c.ctrl.v_full_scale);
    CHECK(F(p, "integ_max") == c.ctrl.integ_max);
    for (int i = 0; i < 9; i++) CHECK(F(p, ("F" + std::to_string(i)).c_str()) == c.est.F[i]);
    for (int i = 0; i < 3; i++) CHECK(F(p, ("B" + std::to_string(i)).c_str()) == c.est.B[i]);
    CHECK(F(p, "cv_rod") == c.est.cv_rod);
    CHECK(F(p, "cc_rod") == c.est.cc_rod);
    CHECK(F(p, "cq_rod") == c.est.cq_rod);
    CHECK(c.est.has_cq == (c.est.cq_rod != 0.0f));
}

namespace {
/** The build's law constants, with a vector's quadratic drag `Cq` when it carries one. */
CtrlParams with_drag(const CtrlParams &base, const Json &in)
{
    CtrlParams p = base;
    if (in.has("Cq")) {
        p.Cq = F(in, "Cq");
        ctrl_precompute(&p);
    }
    return p;
}
}  // namespace

TEST(control_law_parity_with_python_reference)
{
    Json j;
    if (!load(&j)) return;
    RigConfig c;
    rig_default_config(&c);
    const Json &v = j["vectors"];
    CHECK(v.size() >= 100);
    int pwm_off_by_one = 0, drag = 0;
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
        const CtrlParams cp = with_drag(c.ctrl, in);
        const CtrlState s0 = s;
        CtrlOut o;
        ctrl_step(&cp, &l, theta, F(in, "thd_hat"), &s, &o);
        const double rel = 1e-5;
        if (cp.Cq != c.ctrl.Cq) {
            // the drag enters the demand as -Cq thd |thd| (times ff for the PID): against the
            // build's own law on the same input, within the float32 rounding of the terms
            CtrlState sb = s0;
            CtrlOut b;
            ctrl_step(&c.ctrl, &l, theta, F(in, "thd_hat"), &sb, &b);
            const double w = (l.law == LAW_PID) ? l.g[3] : 1.0, thd = F(in, "thd_hat");
            const double dq = -w * (cp.Cq - c.ctrl.Cq) * thd * std::fabs(thd);
            CHECK_NEAR((double)o.u - b.u, dq, 2.0 * rel * out["u_scale"].num + 1e-12);
            drag += std::fabs(dq) > 100.0 * rel * out["u_scale"].num;  // far above the rounding
        }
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
    CHECK(drag >= 20);  // the drag vectors include fast ones, where the term is not lost in rounding
}

/**
 * The firmware's whole control period (ctrl_period) against the pipeline's
 * controller_update over the same ADC sequences, for each estimator and law.
 *
 * One period (the firmware started from the Python state before it): u within
 * 1e-5 of |u| + the summed gain terms + 0.1 N m (float32 rounding of a few terms,
 * 0.1 N m the size of the gravity term G), applied volts (pwm 12/255, what the Python side returns) within
 * 1e-5 of 12 V where PWM agrees, PWM within one count (a value near
 * x.5 may round either way; rarely, at most 0.5% of periods), except where the rate
 * sits at the stick zone's edge (float64's 1e-12 rad/s residue against float32's 0: the
 * Coulomb term's sign; at most 0.5% of periods).
 * Free running (the firmware's own state all along): thd_hat within 1 mrad/s (the
 * telemetry unit): float32 rounding carried through the recursion for the whole
 * sequence. (PWM is not compared free running: near upright one count is ~0.6 mN m
 * of demand, so a 0.1 mrad/s rate difference times kd already moves it.)
 */
TEST(control_period_parity_with_python_reference)
{
    Json j;
    if (!load(&j)) return;
    RigConfig c;
    rig_default_config(&c);
    const Json &cases = j["periods"];
    CHECK(cases.size() >= 9 * 3);
    int worst_pwm = 0, pwm_off = 0, periods = 0, drag_cases = 0, stick_edges = 0;
    double worst_thd = 0.0, worst_du = 0.0;
    for (size_t k = 0; k < cases.size(); k++) {
        const Json &cs = cases[k];
        LawConfig l;
        l.law = (uint8_t)cs["law_code"].num;
        l.alloc = (uint8_t)cs["alloc_code"].num;
        l.weight = F(cs, "weight");
        for (int i = 0; i < 4; i++) l.g[i] = (float)cs["gains"][(size_t)i].num;
        EstConfig ec;
        ec.kind = (uint8_t)cs["kind_code"].num;
        ec.flags = (uint8_t)cs["flags"].num;
        for (int i = 0; i < 3; i++) ec.K[i] = (float)cs["K"][(size_t)i].num;
        ec.lp_a = F(cs, "lp_a");
        const float up = F(cs, "upright_counts"), rpc = F(cs, "rad_per_count");
        ec.dz = (ec.flags & EST_FLAG_DEADZONE) ? 0.5f * rpc : 0.0f;
        ctrl_rest_scale(&c.ctrl, rpc, &ec);  // the vectors' calibration, as a TRIAL does
        // the case's quadratic drag, in the laws and in the prediction, or the build's
        const CtrlParams cp = with_drag(c.ctrl, cs);
        EstParams ep = c.est;
        if (cs.has("cq_rod")) {
            ep.cq_rod = F(cs, "cq_rod");
            ep.has_cq = ep.cq_rod != 0.0f;
            drag_cases += cp.has_cq && ep.has_cq;
        }
        const Json &adc = cs["adc"], &o = cs["out"], &state = o["state"];
        Estimator free_e, e;
        CtrlState free_s = {0.0f, 0, 0, 0, 0}, st = {0.0f, 0, 0, 0, 0};
        est_init(&free_e, adc_to_theta((uint16_t)adc[0].num, up, rpc));
        const size_t n = adc.size();
        for (size_t i = 0; i < n; i++) {
            const float th = adc_to_theta((uint16_t)adc[i].num, up, rpc);
            CtrlOut out;
            ctrl_period(&cp, &ep, &l, &ec, &free_e, &free_s, th, &out);
            const double dthd = std::fabs(out.thd_hat - o["thd_hat"][i].num);
            CHECK(dthd <= 1e-3);
            worst_thd = std::max(worst_thd, dthd);
            // one period from the reference's state
            const Json &x = state[i];
            st.integ = (float)x[0].num;
            e.thm_prev = (float)x[1].num;
            e.thd_lp = (float)x[2].num;
            e.thd_prev = (float)x[3].num;
            e.x[0] = (float)x[4].num;
            e.x[1] = (float)x[5].num;
            e.x[2] = (float)x[6].num;
            e.w = (float)x[7].num;
            st.rest = (uint8_t)x[8].num;  // rest inside the upright code (est flag 0x20)
            st.rest_n = (uint8_t)x[9].num;
            st.flick = (uint8_t)x[10].num;
            st.block = (uint8_t)x[11].num;
            ctrl_period(&cp, &ep, &l, &ec, &e, &st, th, &out);
            const double u = o["u"][i].num, du = std::fabs(out.u - u);
            const double terms = std::fabs(l.g[0] * th) + (std::fabs(l.g[1]) + std::fabs(l.g[2])) *
                                 std::fabs(out.thd_hat);
            CHECK(du <= 1e-5 * (std::fabs(u) + terms + 0.1));
            if (out.pwm1 == (int)o["pwm1"][i].num) CHECK(std::fabs(out.Va1 - o["V1"][i].num) <= 1e-5 * 12.0);
            if (out.pwm2 == (int)o["pwm2"][i].num) CHECK(std::fabs(out.Va2 - o["V2"][i].num) <= 1e-5 * 12.0);
            const int dp = std::max(std::abs(out.pwm1 - (int)o["pwm1"][i].num),
                                    std::abs(out.pwm2 - (int)o["pwm2"][i].num));
            // a rate at the stick zone's edge: float64 leaves a residue (|thd| ~ 1e-12 rad/s) where
            // float32 reads exactly 0, and friction_hat's Coulomb term Cc sgn(thd) differs (Cc / I_eq in
            // thdd_hat, two or three PWM counts); u, without it for the LQR, still agrees above
            const double thd_ref = o["thd_hat"][i].num;
            const bool stick_edge = std::fabs(thd_ref) < 1e-9 && std::fabs(out.thd_hat) < 1e-9 &&
                                    ((thd_ref > 0.0) - (thd_ref < 0.0)) != ((out.thd_hat > 0.0f) - (out.thd_hat < 0.0f));
            if (stick_edge) {
                stick_edges++;
            } else {
                CHECK(dp <= 1);
            }
            worst_pwm = std::max(worst_pwm, stick_edge ? 0 : dp);
            worst_du = std::max(worst_du, du);
            pwm_off += dp > 0;
            periods++;
        }
    }
    std::fprintf(stderr, "  control period parity over %d periods (%d cases with drag Cq): free-running "
                 "worst |d thd_hat| %.3g rad/s; one period worst |d u| %.3g N m, |d pwm| %d (%d periods "
                 "off by one, %d at the stick zone's edge)\n", periods, drag_cases, worst_thd, worst_du, worst_pwm,
                 pwm_off, stick_edges);
    CHECK(drag_cases >= 12);
    CHECK(stick_edges * 200 <= periods);   // a rounding coincidence, not a habit
    CHECK(pwm_off * 200 <= periods);
}
