// NmpcFormulation (include/dcmpc/controllers/nmpc/formulation.hpp): the end-of-step relation as
// the exact LIPFM closed form, Jacobians against finite differences, the stage dynamics, the
// condensed (and stage-wise) sub-QP against the full multiple-shooting sub-QP, the bounds of
// eqs. (8)-(12) and the frame (in)dependence of the stage data.
#include "dcmpc/controllers/nmpc/condensed_qp.hpp"
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/model/lipfm.hpp"
#include "dcmpc/solvers/box_qp.hpp"
#include "dcmpc/solvers/proxqp_backend.hpp"
#include "solvers/riccati_box_qp.hpp"  // private to the core (src/)
#include "test_utils.hpp"

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <memory>
#include <random>
#include <vector>

namespace {

using namespace dcmpc;
using namespace dcmpc::nmpc;
using test::RandomProblem;

const RobotParameters kRobot{};
const double kOmega = kRobot.omega();

NmpcParameters consistent_params(int H = 15) {
  NmpcParameters p = test::nmpc_for(kRobot);
  p.horizon = H;
  return p;
}
NmpcParameters reference_params(int H = 15) {
  NmpcParameters p = test::reference_for(kRobot);
  p.horizon = H;
  return p;
}

// One single-support stage (phase 3 of 11, step adjustable) at time ts of a step of duration T,
// DCM error xi_err, reference DCM xi_ref, support foot u; a horizon of length 1.
RandomProblem one_stage_problem(double ts, double T, const Vec2& xi_err, const Vec2& xi_ref, const Vec2& u) {
  RandomProblem pb;
  pb.in.phase = 3;
  pb.in.phase_count = 11;
  pb.in.step_adjustable = true;
  pb.in.time_in_phase = ts;
  pb.in.step_duration_ref = T;
  pb.in.dcm_error = xi_err;
  pb.in.dcm_ref = xi_ref;
  pb.in.support_foot = u;
  pb.horizon.length = 1;
  pb.horizon.phase[0] = 3;
  pb.horizon.time_in_phase[0] = ts;
  pb.horizon.step_duration[0] = T;
  pb.horizon.dcm[0] = xi_ref;
  pb.horizon.foothold[0] = u;
  pb.in.horizon = &pb.horizon;
  return pb;
}

// ------------------------------------------------------------------------------------------------
// (a) The end-of-step relation is the exact LIPFM closed form.
//
// Per axis, at time t_s in a step with support foot u and nominal end T, the actual DCM is
// xi = xi_ref + xi_err and the actual CMP u + c (c = p_c + k theta''). Under a constant CMP the
// DCM obeys xi(t + h) = p + (xi(t) - p) e^{omega h} (propagate_dcm), so
//   actual DCM at the adapted end:    xi(T + dT) = u + c + (xi_ref + xi_err - u - c) e^{omega (T + dT - t_s)}
//   reference DCM at the nominal end: xi_ref(T) = u + (xi_ref - u) e^{omega (T - t_s)}
// (the reference CMP during the step is the support foot). With E = e^{omega (T - t_s)},
// r = xi_ref - u and e = e^{omega dT}:
//   xi(T + dT) - xi_ref(T) = c + (r - c) E e + xi_err E e - r E
//                          = r E (e - 1) + (xi_err - c) E e + c.
// The next foot moves by du and the DCM offset at touchdown changes by db, with
// du + db = xi(T + dT) - xi_ref(T): the relation the formulation imposes (consistent variant).
TEST(NmpcFormulation, EndOfStepRelationIsTheExactClosedForm) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> U(-1.0, 1.0), P(0.0, 1.0);
  double worst_closed = 0.0, worst_residual = 0.0, worst_reference = 0.0;
  NmpcParameters pc = consistent_params(1), pr = reference_params(1);
  NmpcFormulation fc(pc), fr(pr);
  const Vec2 k(pc.cmp_per_hip_accel[1], pc.cmp_per_hip_accel[0]);  // x: pitch, y: roll
  for (int rep = 0; rep < 300; ++rep) {
    const double T = 0.4 + 0.6 * P(rng);
    const double ts = 0.98 * T * P(rng);
    const double dT = std::max(ts - T, -0.2) + (0.25 + std::min(T - ts, 0.2)) * P(rng);  // T + dT >= t_s
    const Vec2 u(2.0 * U(rng), 2.0 * U(rng));
    const Vec2 xi_ref = u + Vec2(0.1 * U(rng), 0.1 * U(rng));
    const Vec2 xi_err(0.1 * U(rng), 0.1 * U(rng));
    const Vec2 c(0.1 * U(rng), 0.08 * U(rng));
    const double E = std::exp(kOmega * (T - ts)), e = std::exp(kOmega * dT);
    Vec2 relation, simulated;
    for (int a = 0; a < 2; ++a) {
      const double xi_end = propagate_dcm(xi_ref[a] + xi_err[a], u[a] + c[a], kOmega, T + dT - ts);
      const double ref_end = propagate_dcm(xi_ref[a], u[a], kOmega, T - ts);
      simulated[a] = xi_end - ref_end;
      relation[a] = (xi_ref[a] - u[a]) * E * (e - 1.0) + (xi_err[a] - c[a]) * E * e + c[a];
    }
    worst_closed = std::max(worst_closed, (relation - simulated).cwiseAbs().maxCoeff());
    EXPECT_LT((relation - simulated).cwiseAbs().maxCoeff(), 1e-12) << "rep " << rep;

    // The formulation's residual vanishes at du + db = xi(T + dT) - xi_ref(T) (one stage, with
    // a hip share in c and the dynamics row satisfied).
    RandomProblem pb = one_stage_problem(ts, T, xi_err, xi_ref, u);
    fc.set_input(pb.in);
    EXPECT_NEAR(fc.time_lever(0), E, 1e-13 * E);
    EXPECT_LT((fc.dcm_ref_lever(0) - (xi_ref - u)).cwiseAbs().maxCoeff(), 1e-15);
    Eigen::VectorXd v = Eigen::VectorXd::Zero(kStageSize);
    const Vec2 hip(5.0 * U(rng), 5.0 * U(rng));  // (roll, pitch)
    v[kHipRoll] = hip[0];
    v[kHipPitch] = hip[1];
    v[kZmpX] = c.x() - k.x() * hip[1];
    v[kZmpY] = c.y() - k.y() * hip[0];
    v[kTime] = dT;
    const Vec2 du(0.2 * U(rng), 0.2 * U(rng));
    v[kStepX] = du.x();
    v[kStepY] = du.y();
    v[kOffsetX] = simulated.x() - du.x();
    v[kOffsetY] = simulated.y() - du.y();
    const Vec2 xi1(propagate_dcm(xi_err.x(), c.x(), kOmega, pc.stage_time),
                   propagate_dcm(xi_err.y(), c.y(), kOmega, pc.stage_time));
    v[kStateX] = xi1.x();
    v[kStateY] = xi1.y();
    Eigen::VectorXd res(4);
    fc.residual(v, res);
    worst_residual = std::max(worst_residual, res.cwiseAbs().maxCoeff());
    EXPECT_LT(res.cwiseAbs().maxCoeff(), 1e-12) << "rep " << rep << ": " << res.transpose();

    // The reference variant uses the world-frame xi_ref (r = xi_ref): its relation differs from
    // the closed form by exactly u E (e - 1), i.e. it is the closed form only for u = 0.
    fr.set_input(pb.in);
    Eigen::VectorXd rr(4);
    fr.residual(v, rr);
    for (int a = 0; a < 2; ++a) {
      const double expected = -u[a] * E * (e - 1.0);  // F_ref - F_consistent
      worst_reference = std::max(worst_reference, std::abs((rr[2 + a] - res[2 + a]) - expected));
      EXPECT_NEAR(rr[2 + a] - res[2 + a], expected, 1e-12 * (1.0 + std::abs(expected)));
    }
  }
  std::cout << "[ end-of-step relation ] max |closed form - simulation| " << worst_closed
            << ", max formulation residual at the simulated end " << worst_residual
            << ", reference-variant offset error " << worst_reference << "\n";
}

// ------------------------------------------------------------------------------------------------
// (b) Jacobians of fill_equalities against central differences of residual().
TEST(NmpcFormulation, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(32);
  // consistent, reference, consistent with the adapted nominal offset (adapted_offset = 1 and 2)
  for (const int variant : {0, 1, 2, 3}) {
    const bool consistent = variant != 1;
    NmpcParameters p = consistent ? consistent_params() : reference_params();
    if (variant >= 2) p.adapted_offset = variant - 1;
    NmpcFormulation f(p);
    const int n = f.variables(), m = f.equalities(), H = f.horizon();
    DenseQp qp(n, m, 0);
    double worst = 0.0, worst_b = 0.0;
    int slopes_changed = 0;  // adapted_offset: relations whose delta T slope the term changes (coverage)
    NmpcParameters p_off = p;
    p_off.adapted_offset = 0;
    NmpcFormulation f_off(p_off);
    for (int rep = 0; rep < 8; ++rep) {
      const RandomProblem pb = test::random_problem(rng, H, p.stage_time);
      f.set_input(pb.in);
      f_off.set_input(pb.in);
      const Eigen::VectorXd v = test::random_point(rng, H, rep == 0 ? 0.0 : 1.0);
      for (int i = 0; i < H; ++i)
        for (int a = 0; a < 2; ++a)
          slopes_changed += std::abs(f.linearise_relation(v, i, a).gT - f_off.linearise_relation(v, i, a).gT) > 1e-3;
      f.fill_equalities(v, qp);
      Eigen::VectorXd F(m), Fp(m), Fm(m);
      f.residual(v, F);
      // b = A(v) v - F(v)
      const Eigen::VectorXd b_check = qp.A * v - F;
      worst_b = std::max(worst_b, (b_check - qp.b).cwiseAbs().maxCoeff() / (1.0 + qp.b.cwiseAbs().maxCoeff()));
      for (int j = 0; j < n; ++j) {
        const double h = 1e-6 * std::max(1.0, std::abs(v[j]));
        Eigen::VectorXd vp = v, vm = v;
        vp[j] += h;
        vm[j] -= h;
        f.residual(vp, Fp);
        f.residual(vm, Fm);
        for (int r = 0; r < m; ++r) {
          const double fd = (Fp[r] - Fm[r]) / (2.0 * h);
          const double err = std::abs(fd - qp.A(r, j)) / std::max(1.0, std::abs(qp.A(r, j)));
          worst = std::max(worst, err);
          if (err >= 1e-6) ADD_FAILURE() << "variant " << variant << " rep " << rep << " row " << r
                                         << " col " << j << ": A " << qp.A(r, j) << " fd " << fd;
        }
      }
    }
    std::cout << "[ jacobian ] " << (consistent ? "consistent" : "reference") << " adapted_offset "
              << p.adapted_offset << ": max relative error " << worst
              << ", max |A v - F - b| (relative) " << worst_b << "\n";
    EXPECT_LT(worst, 1e-6);
    EXPECT_LT(worst_b, 1e-13);
    if (variant >= 2) EXPECT_GT(slopes_changed, 20) << "adapted_offset " << p.adapted_offset;
  }
}

// ------------------------------------------------------------------------------------------------
// (c) Stage dynamics.
TEST(NmpcFormulation, ConsistentDynamicsAreExactReferenceIsForwardEuler) {
  const NmpcParameters pc = consistent_params(), pr = reference_params();
  NmpcFormulation fc(pc), fr(pr);
  const double D = pc.stage_time;
  EXPECT_DOUBLE_EQ(fc.alpha(), std::exp(kOmega * D));
  EXPECT_DOUBLE_EQ(fc.beta(), fc.alpha() - 1.0);
  EXPECT_DOUBLE_EQ(fr.alpha(), 1.0 + kOmega * D);
  EXPECT_DOUBLE_EQ(fr.beta(), kOmega * D);
  // one stage of xi_{i+1} = alpha xi_i - beta c_i is propagate_dcm over Delta (exact)
  std::mt19937 rng(33);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  double worst = 0.0, euler_gap = 0.0;
  for (int rep = 0; rep < 1000; ++rep) {
    const double xi = 0.2 * U(rng), c = 0.1 * U(rng);
    const double exact = propagate_dcm(xi, c, kOmega, D);
    worst = std::max(worst, std::abs(fc.alpha() * xi - fc.beta() * c - exact));
    euler_gap = std::max(euler_gap, std::abs(fr.alpha() * xi - fr.beta() * c - exact) / std::max(std::abs(xi - c), 1e-12));
  }
  EXPECT_LT(worst, 1e-15);
  // forward Euler misses (e^{omega Delta} - 1 - omega Delta) (xi - c) per stage
  EXPECT_NEAR(euler_gap, std::exp(kOmega * D) - 1.0 - kOmega * D, 1e-12);
  // the whole horizon: states chained with propagate_dcm satisfy every dynamics row
  const RandomProblem pb = test::walk_problem(3, 0.2, fc.horizon(), D);
  fc.set_input(pb.in);
  Eigen::VectorXd v = test::random_point(rng, fc.horizon());
  Vec2 x = fc.initial_error();
  const Vec2 k(pc.cmp_per_hip_accel[1], pc.cmp_per_hip_accel[0]);
  for (int i = 0; i < fc.horizon(); ++i) {
    const int o = kStageSize * i;
    const Vec2 c(v[o + kZmpX] + k.x() * v[o + kHipPitch], v[o + kZmpY] + k.y() * v[o + kHipRoll]);
    x = Vec2(propagate_dcm(x.x(), c.x(), kOmega, D), propagate_dcm(x.y(), c.y(), kOmega, D));
    v[o + kStateX] = x.x();
    v[o + kStateY] = x.y();
  }
  Eigen::VectorXd res(fc.equalities());
  fc.residual(v, res);
  double dyn = 0.0;
  for (int i = 0; i < fc.horizon(); ++i) dyn = std::max({dyn, std::abs(res[4 * i]), std::abs(res[4 * i + 1])});
  EXPECT_LT(dyn, 1e-14);
  std::cout << "[ dynamics ] consistent max |alpha xi - beta c - exact| " << worst << ", chained horizon residual "
            << dyn << "; Euler gap per stage per unit (xi - c) " << euler_gap << "\n";
}

// ------------------------------------------------------------------------------------------------
// (d) Condensed = full: at random linearisation points and inputs, the condensed box QP
// (fill_condensed, BoxQpSolver, expand) and the stage-wise QP (fill_stagewise, Riccati active set,
// expand) give the same new iterate as the full multiple-shooting QP (fill_cost, fill_bounds,
// fill_equalities) solved by ProxQP at tolerance 1e-12 (a fresh backend per problem).
TEST(NmpcFormulation, CondensedSubQpEqualsFullSubQp) {
  std::mt19937 rng(34);
  double worst_condensed = 0.0, worst_stagewise = 0.0, worst_full_violation = 0.0;
  int problems = 0, active_bounds = 0, prox_capped = 0;
  int terminal_active = 0;
  // consistent, reference, consistent predicting the return PD, consistent with the terminal capture
  // condition (and the return PD)
  // (variant 4: consistent with the disturbance feedforward's shift on the first 4 stages)
  // (variant 5: consistent with the adapted nominal offset, adapted_offset = 2 at H = 15, else 1)
  for (const int variant : {0, 1, 2, 3, 4, 5}) {
    const bool consistent = variant != 1;
    for (const int H : {15, 20, 6}) {
      NmpcParameters p = consistent ? consistent_params(H) : reference_params(H);
      if (variant == 4) p.disturbance_stages = 4;
      if (variant == 5) p.adapted_offset = H == 15 ? 2 : 1;
      if (variant >= 2 && variant != 5) {
        p.return_kp = 6.0;
        p.return_kd = 4.0;
      }
      if (variant == 3) {
        p.terminal_capture = true;
        p.terminal_capture_weight = 1e5;
      }
      NmpcFormulation f(p);
      DenseQp full(f.variables(), f.equalities(), 0), reduced(f.reduced_variables(), 0, 0);
      NmpcStageQp stage;
      RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon> riccati;
      BoxQpSolver box(reduced.n);
      QpSolution sb(reduced.n, 0, 0);
      Eigen::VectorXd w_condensed(f.variables()), w_stagewise(f.variables()), z(f.reduced_variables());
      for (int rep = 0; rep < 5; ++rep) {
        RandomProblem pb = rep == 0 ? test::walk_problem(3, 0.55, H, p.stage_time) : test::random_problem(rng, H, p.stage_time);
        if (rep == 1) pb.in.dcm_error = Vec2(0.25, -0.15);  // a large push: many bounds active
        if (variant == 3 && rep == 0) pb.in.dcm_error = Vec2(0.3, 0.2);  // the terminal term active
        if (variant == 3) pb.in.swing_yaw = 0.15 * (rep % 3) - 0.1;  // delta u box in the landing foot's axes
        if (variant == 4) f.set_disturbance_shift(Vec2(0.3 * (rep - 2), -0.2 * rep));
        if (variant >= 2 && variant != 5) {  // a leaning torso: the return PD's CMP shift is part of the prediction
          pb.in.torso_angle = Vec2(0.3, -0.2);
          pb.in.torso_velocity = Vec2(0.5, 0.1);
        }
        f.set_input(pb.in);
        const Eigen::VectorXd v = rep == 0 ? Eigen::VectorXd::Zero(f.variables()) : test::random_point(rng, H);
        f.fill_cost(full);
        f.fill_bounds(full);
        f.fill_equalities(v, full);
        f.fill_terminal_cost(v, full);
        if (variant == 3)
          for (int a = 0; a < 2; ++a) {
            double s = 0.0;
            if (f.terminal_target(v, a, s)) ++terminal_active;
          }
        ProxQpBackend prox(full.n, full.n_eq, 0);
        QpSolution sp(full.n, full.n_eq, 0);
        QpSettings tight;
        tight.tolerance = 1e-12;
        tight.max_iterations = 1000;
        const QpStatus ps = prox.solve(full, sp, tight);
        ASSERT_TRUE(ps == QpStatus::kSolved || ps == QpStatus::kIterationCap) << to_string(ps);
        if (ps == QpStatus::kIterationCap) ++prox_capped;
        worst_full_violation = std::max(worst_full_violation, qp_constraint_violation(full, sp.x));

        CondensedQpBuilder(f).fill(f, v, reduced);
        box.reset();
        ASSERT_EQ(box.solve(reduced, sb, QpSettings{}), QpStatus::kSolved);
        f.expand(sb.x, v, w_condensed);

        f.fill_stagewise(v, stage);
        riccati.reset();
        ASSERT_EQ(riccati.solve(stage, 1000, false), StagewiseStatus::kSolved);
        for (int i = 0; i < H; ++i) z.segment<kReducedStageSize>(kReducedStageSize * i) = riccati.u(i);
        f.expand(z, v, w_stagewise);

        const double dc = (w_condensed - sp.x).cwiseAbs().maxCoeff();
        const double ds = (w_stagewise - sp.x).cwiseAbs().maxCoeff();
        worst_condensed = std::max(worst_condensed, dc);
        worst_stagewise = std::max(worst_stagewise, ds);
        EXPECT_LT(dc, 1e-7) << (consistent ? "consistent" : "reference") << " H " << H << " rep " << rep;
        EXPECT_LT(ds, 1e-7) << (consistent ? "consistent" : "reference") << " H " << H << " rep " << rep;
        // the expanded condensed iterate satisfies the full QP's constraints to round-off
        EXPECT_LT(qp_constraint_violation(full, w_condensed), 1e-12);
        for (int i = 0; i < reduced.n; ++i)
          if (reduced.lb[i] < reduced.ub[i] && (sb.x[i] == reduced.lb[i] || sb.x[i] == reduced.ub[i])) ++active_bounds;
        ++problems;
      }
    }
  }
  std::cout << "[ condensed = full ] " << problems << " sub-QPs (" << active_bounds
            << " active non-fixed bounds): max |condensed - full| " << worst_condensed
            << ", max |stage-wise - full| " << worst_stagewise << ", ProxQP max constraint violation "
            << worst_full_violation << ", ProxQP at its iteration cap " << prox_capped << "\n";
  RecordProperty("condensed_vs_full_max_abs_diff_e12", static_cast<int>(std::lround(worst_condensed * 1e12)));
  EXPECT_GT(active_bounds, 20);
  std::cout << "[ condensed = full ] terminal capture term active on " << terminal_active << " axes\n";
  EXPECT_GT(terminal_active, 5);  // the comparison covers the terminal term, not only its inactive side
}

// The disturbance feedforward (NmpcParameters::disturbance_stages = K): a CMP shift s over the first
// h = K Delta of stage 0, then none: the relation is the closed form of that piecewise-constant CMP (exact
// while the touchdown is at least h away), and the dynamics row the closed form over one stage.
TEST(NmpcFormulation, DisturbanceShiftEntersTheRelationOverItsHoldTime) {
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> U(-1.0, 1.0), P(0.0, 1.0);
  double worst = 0.0;
  for (const int K : {1, 3}) {
    NmpcParameters p = consistent_params(1);
    p.disturbance_stages = K;
    NmpcFormulation f(p);
    const double h = std::min(K, f.horizon()) * p.stage_time;  // one stage: h = Delta
    for (int rep = 0; rep < 100; ++rep) {
      const double T = 0.5 + 0.3 * P(rng), ts = 0.3 * T * P(rng);
      const double dT = -0.1 * P(rng);  // T + dT - ts >= h
      const Vec2 u(U(rng), U(rng)), xi_ref = u + Vec2(0.1 * U(rng), 0.1 * U(rng)), xi_err(0.1 * U(rng), 0.1 * U(rng));
      const Vec2 c(0.05 * U(rng), 0.05 * U(rng)), s(0.5 * U(rng), 0.5 * U(rng));
      RandomProblem pb = one_stage_problem(ts, T, xi_err, xi_ref, u);
      f.set_disturbance_shift(s);
      f.set_input(pb.in);
      Eigen::VectorXd v = Eigen::VectorXd::Zero(kStageSize);
      v[kZmpX] = c.x();
      v[kZmpY] = c.y();
      v[kTime] = dT;
      for (int a = 0; a < 2; ++a) {
        // the DCM: CMP u + c + s for h (the shift covers the whole stage here: h >= Delta), then u + c
        const double mid = propagate_dcm(xi_ref[a] + xi_err[a], u[a] + c[a] + s[a], kOmega, h);
        const double end = propagate_dcm(mid, u[a] + c[a], kOmega, T + dT - ts - h);
        const double ref_end = propagate_dcm(xi_ref[a], u[a], kOmega, T - ts);
        const double rhs = f.linearise_relation(v, 0, a).rhs;  // du + db at v
        worst = std::max(worst, std::abs(rhs - (end - ref_end)));
        EXPECT_NEAR(rhs, end - ref_end, 1e-12) << "K " << K << " rep " << rep;
      }
      // the dynamics row: xi_1 = the closed form over Delta with the CMP offset c + s
      Eigen::VectorXd res(4);
      v[kStateX] = propagate_dcm(xi_err.x(), c.x() + s.x(), kOmega, p.stage_time);
      v[kStateY] = propagate_dcm(xi_err.y(), c.y() + s.y(), kOmega, p.stage_time);
      f.residual(v, res);
      EXPECT_LT(res.head<2>().cwiseAbs().maxCoeff(), 1e-12) << "K " << K << " rep " << rep;
    }
  }
  std::cout << "[ disturbance shift ] max |relation - piecewise closed form| " << worst << "\n";
}

// The adapted nominal offset (NmpcParameters::adapted_offset, docs/formulation.md §12): the relation's right-hand
// side less b(T + dT) - b(T), b the end-of-step offset of the periodic gait with the stage's nominal stride L =
// u_next - u. Checked against the periodic gait itself, not the formula: b is the fixed point of one step of the
// closed form, b = xi(T') - u_next with xi(0) = u + b_prev: forward b = -L + b e^{omega T'} (every stride L),
// lateral b' = -b (alternating strides +-L_y) with -b = -L_y + b e^{omega T'}; mode 2 scales the forward stride
// to L_x T'/T and moves the foothold by L_x dT / T. The stride is that of the stage's phase table.
TEST(NmpcFormulation, AdaptedOffsetIsThePeriodicGaitsOffsetAtTheAdaptedDuration) {
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> P(0.0, 1.0);
  double worst = 0.0;
  int checked = 0;
  for (const int mode : {1, 2}) {
    NmpcParameters off_p = consistent_params(15), on_p = off_p;
    on_p.adapted_offset = mode;
    NmpcFormulation off(off_p), on(on_p);
    for (int rep = 0; rep < 60; ++rep) {
      const double t_s = 0.05 + 0.4 * P(rng);
      RandomProblem pb = test::walk_problem(2 + rep % 3, t_s, 15, 0.025);
      pb.in.dcm_error = Vec2(0.2 * P(rng) - 0.1, 0.2 * P(rng) - 0.1);
      off.set_input(pb.in);
      on.set_input(pb.in);
      const Vec2 L = pb.horizon.phase_foothold[1] - pb.horizon.foothold[0];
      ASSERT_GT(L.norm(), 0.05);
      EXPECT_LT((on.adapted_stride(0) - L).cwiseAbs().maxCoeff(), 1e-15);
      const double T = on.phase_duration(0);
      Eigen::VectorXd v = test::random_point(rng, 15, 1.0);
      v[kTime] = std::max(-0.2 * P(rng), t_s - T);  // a delta T the bounds allow
      const double Tp = T + v[kTime];
      // the periodic offsets by their fixed-point property (bisection-free: solved, then checked)
      auto forward = [&](double stride, double dur) {
        const double b = stride / (std::exp(kOmega * dur) - 1.0);
        EXPECT_NEAR(-stride + b * std::exp(kOmega * dur), b, 1e-14);  // one step of the closed form returns b
        return b;
      };
      auto lateral = [&](double stride, double dur) {
        const double b = -stride / (1.0 + std::exp(kOmega * dur));
        EXPECT_NEAR(-(-stride) + b * std::exp(kOmega * dur), -b, 1e-14);  // the next stride is -L_y: b' = -b
        return b;
      };
      const double dx = mode == 1 ? forward(L.x(), Tp) - forward(L.x(), T)
                                  : L.x() * (Tp - T) / T + forward(L.x() * Tp / T, Tp) - forward(L.x(), T);
      const double dy = lateral(L.y(), Tp) - lateral(L.y(), T);
      for (int a = 0; a < 2; ++a) {
        const double expected = off.linearise_relation(v, 0, a).rhs - (a == 0 ? dx : dy);
        const double got = on.linearise_relation(v, 0, a).rhs;
        worst = std::max(worst, std::abs(got - expected));
        EXPECT_NEAR(got, expected, 1e-13) << "mode " << mode << " rep " << rep << " axis " << a;
        ++checked;
      }
      // no term at delta T = 0 (the nominal gait), and none without a following single support
      Eigen::VectorXd v0 = v;
      v0[kTime] = 0.0;
      for (int a = 0; a < 2; ++a)
        EXPECT_NEAR(on.linearise_relation(v0, 0, a).rhs, off.linearise_relation(v0, 0, a).rhs, 1e-15);
    }
    // the last single support before the final double support: no stride, the relation unchanged
    RandomProblem last = test::walk_problem(9, 0.2, 15, 0.025);
    on.set_input(last.in);
    EXPECT_EQ(on.adapted_stride(0), Vec2::Zero());
  }
  std::cout << "[ adapted offset ] " << checked << " relations: max |rhs - (rhs_off - (b(T + dT) - b(T)))| " << worst
            << " m\n";
}

// ------------------------------------------------------------------------------------------------
// (d') The loop adds the return PD -kp theta - kd theta' to the hip command. The consistent variant
// predicts its CMP shift k (-kp theta_i - kd theta'_i) along the torso's free motion under that PD
// (theta'' = -kp theta - kd theta'), sampled at the stage starts; the reference variant does not.
TEST(NmpcFormulation, ReturnPdCmpShiftFollowsTheTorsosFreeMotion) {
  NmpcParameters p = consistent_params(15);
  p.return_kp = 6.0;
  p.return_kd = 4.0;
  NmpcFormulation f(p);
  RandomProblem pb = test::walk_problem(3, 0.2, 15, p.stage_time);
  pb.in.torso_angle = Vec2(0.3, -0.2);       // (roll, pitch)
  pb.in.torso_velocity = Vec2(0.5, 0.1);
  f.set_input(pb.in);
  Vec2 q = pb.in.torso_angle, v = pb.in.torso_velocity;
  const int sub = 2000;  // RK4 steps per stage: the free motion to ~1e-14
  const double h = p.stage_time / sub;
  auto accel = [&](const Vec2& qq, const Vec2& vv) { return Vec2(-p.return_kp * qq - p.return_kd * vv); };
  double worst = 0.0;
  for (int i = 0; i < 15; ++i) {
    const Vec2 pd = accel(q, v);  // (roll, pitch)
    const Vec2 expected(p.cmp_per_hip_accel[1] * pd[1], p.cmp_per_hip_accel[0] * pd[0]);  // x <- pitch, y <- roll
    worst = std::max(worst, (f.known_cmp_shift(i) - expected).cwiseAbs().maxCoeff());
    for (int s = 0; s < sub; ++s) {
      const Vec2 k1q = v, k1v = accel(q, v);
      const Vec2 k2q = v + 0.5 * h * k1v, k2v = accel(q + 0.5 * h * k1q, v + 0.5 * h * k1v);
      const Vec2 k3q = v + 0.5 * h * k2v, k3v = accel(q + 0.5 * h * k2q, v + 0.5 * h * k2v);
      const Vec2 k4q = v + h * k3v, k4v = accel(q + h * k3q, v + h * k3v);
      q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
      v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_GT(f.known_cmp_shift(0).cwiseAbs().maxCoeff(), 1e-3);  // a real shift (8 mm in y here)
  // zero inputs: the predicted states follow xi_{i+1} = alpha xi_i - beta d_i (the residual is zero)
  Eigen::VectorXd w = Eigen::VectorXd::Zero(f.variables());
  Vec2 xi = pb.in.dcm_error;
  for (int i = 0; i < 15; ++i) {
    xi = f.alpha() * xi - f.beta() * f.known_cmp_shift(i);
    w.segment<2>(NmpcFormulation::index(i, kStateX)) = xi;
  }
  Eigen::VectorXd r(f.equalities());
  f.residual(w, r);
  for (int i = 0; i < 15; ++i) EXPECT_LT(r.segment<2>(4 * i).cwiseAbs().maxCoeff(), 1e-12) << "stage " << i;
  // the reference variant (the released code) does not know the PD
  NmpcParameters ref = reference_params(15);
  ref.return_kp = 6.0;
  ref.return_kd = 4.0;
  NmpcFormulation g(ref);
  g.set_input(pb.in);
  EXPECT_EQ(g.known_cmp_shift(0), Vec2::Zero());
}

// ------------------------------------------------------------------------------------------------
// (e) Bounds (eqs. (8)-(12)) as stated in formulation.cpp / docs/formulation.md section 5.
struct Box {
  double lo, hi;
};
Box bound(const NmpcFormulation& f, int stage, int k) {
  return {f.lower()[NmpcFormulation::index(stage, k)], f.upper()[NmpcFormulation::index(stage, k)]};
}

TEST(NmpcFormulation, BoundsConsistentVariant) {
  const NmpcParameters p = consistent_params();
  const NmpcLimits& L = p.limits;
  NmpcFormulation f(p);
  const int H = f.horizon();
  const double D = p.stage_time;
  // phase 3, 0.6 s into a 0.7 s step: stages 0..3 in phase 3, stages 4..14 in phase 4
  RandomProblem pb = test::walk_problem(3, 0.6, H, D);
  ControllerInput& in = pb.in;
  in.control_period = 0.002;
  in.zmp_offset_min = Vec2(-0.02, -0.1);  // narrower than the foot in x (lower), wider in y
  in.zmp_offset_max = Vec2(0.05, 0.03);
  in.hip_accel_min = Vec2(-3.0, -30.0);
  in.hip_accel_max = Vec2(2.0, 30.0);
  in.previous_step_position_change = Vec2(0.05, -0.19);
  f.set_input(in);
  int current = 0;
  for (int i = 0; i < H; ++i) {
    const bool cur = pb.horizon.phase[static_cast<size_t>(i)] == in.phase;
    current += cur;
    const double tau = pb.horizon.time_in_phase[static_cast<size_t>(i)];
    const double T = pb.horizon.step_duration[static_cast<size_t>(i)];
    // states and delta_b: free
    for (int k : {kStateX, kStateY, kOffsetX, kOffsetY}) {
      EXPECT_EQ(bound(f, i, k).lo, -kFree);
      EXPECT_EQ(bound(f, i, k).hi, kFree);
    }
    // (8) control ZMP: the foot, and in the current phase also the support region
    for (int a = 0; a < 2; ++a) {
      const Box z = bound(f, i, kZmpX + a);
      const double lo = cur ? std::max(-L.zmp_offset_max[a], in.zmp_offset_min[a]) : -L.zmp_offset_max[a];
      const double hi = cur ? std::min(L.zmp_offset_max[a], in.zmp_offset_max[a]) : L.zmp_offset_max[a];
      EXPECT_DOUBLE_EQ(z.lo, lo) << "stage " << i << " axis " << a;
      EXPECT_DOUBLE_EQ(z.hi, hi) << "stage " << i << " axis " << a;
      EXPECT_GE(z.lo, -L.zmp_offset_max[a]);
      EXPECT_LE(z.hi, L.zmp_offset_max[a]);
    }
    // (9), (11), (12) step position: +-max; current phase also prev +- reach,
    // reach = foot_speed * tick (stage 0) or foot_speed * i * Delta (stage i >= 1)
    for (int a = 0; a < 2; ++a) {
      const Box u = bound(f, i, kStepX + a);
      double lo = -L.step_position_change_max[a], hi = L.step_position_change_max[a];
      if (cur) {
        const double reach = L.foot_speed_max[a] * (i == 0 ? in.control_period : i * D);
        const double prev = in.previous_step_position_change[a];
        lo = std::max(lo, prev - reach);
        hi = std::min(hi, prev + reach);
      }
      EXPECT_NEAR(u.lo, lo, 1e-15) << "stage " << i << " axis " << a;
      EXPECT_NEAR(u.hi, hi, 1e-15) << "stage " << i << " axis " << a;
    }
    // (10) step time: [min, max], and the step cannot end before the stage's own time
    const Box t = bound(f, i, kTime);
    EXPECT_DOUBLE_EQ(t.hi, L.step_time_change_max);
    EXPECT_NEAR(t.lo, std::min(std::max(L.step_time_change_min, tau - T), L.step_time_change_max), 1e-15) << "stage " << i;
    EXPECT_GE(T + t.lo, tau - 1e-12) << "stage " << i;
    // (9) hip: +-max; stage 0 also inside the torso's interval of this tick
    for (int a = 0; a < 2; ++a) {
      const Box h = bound(f, i, kHipRoll + a);
      const double lo = i == 0 ? std::max(-L.hip_accel_max[a], in.hip_accel_min[a]) : -L.hip_accel_max[a];
      const double hi = i == 0 ? std::min(L.hip_accel_max[a], in.hip_accel_max[a]) : L.hip_accel_max[a];
      EXPECT_DOUBLE_EQ(h.lo, lo) << "stage " << i << " axis " << a;
      EXPECT_DOUBLE_EQ(h.hi, hi) << "stage " << i << " axis " << a;
    }
  }
  EXPECT_EQ(current, 4);
  // the explicit numbers of stage 0 and 1 (tick 2 ms, Delta 25 ms)
  EXPECT_NEAR(bound(f, 0, kStepX).lo, 0.05 - 0.7 * 0.002, 1e-15);
  EXPECT_NEAR(bound(f, 0, kStepX).hi, 0.05 + 0.7 * 0.002, 1e-15);
  EXPECT_NEAR(bound(f, 1, kStepY).lo, -0.2, 1e-15);  // -0.19 - 0.015 clipped to -0.2
  EXPECT_NEAR(bound(f, 1, kStepY).hi, -0.19 + 0.6 * 0.025, 1e-15);
  EXPECT_NEAR(bound(f, 3, kStepX).hi, 0.05 + 0.7 * 3 * 0.025, 1e-15);
  EXPECT_NEAR(bound(f, 0, kTime).lo, -0.1, 1e-15);   // tau - T = 0.6 - 0.7
  EXPECT_NEAR(bound(f, 3, kTime).lo, -0.025, 1e-12);  // 0.675 - 0.7
  EXPECT_NEAR(bound(f, 5, kTime).lo, -0.2, 1e-15);    // next phase, tau = 0.025
  EXPECT_EQ(bound(f, 0, kHipRoll).lo, -3.0);
  EXPECT_EQ(bound(f, 0, kHipRoll).hi, 2.0);

  // step_adjustable = false: delta u = 0 in the current phase (the next phase keeps its range)
  in.step_adjustable = false;
  f.set_input(in);
  for (int i = 0; i < H; ++i) {
    const bool cur = pb.horizon.phase[static_cast<size_t>(i)] == in.phase;
    for (int a = 0; a < 2; ++a) {
      const Box u = bound(f, i, kStepX + a);
      if (cur) {
        EXPECT_EQ(u.lo, 0.0) << "stage " << i;
        EXPECT_EQ(u.hi, 0.0) << "stage " << i;
      } else {
        EXPECT_EQ(u.lo, -L.step_position_change_max[a]);
        EXPECT_EQ(u.hi, L.step_position_change_max[a]);
      }
    }
  }
  in.step_adjustable = true;

  // previous delta u outside the range: the interval collapses onto the nearest feasible value
  in.previous_step_position_change = Vec2(0.35, 0.0);
  f.set_input(in);
  EXPECT_EQ(bound(f, 0, kStepX).lo, 0.3);
  EXPECT_EQ(bound(f, 0, kStepX).hi, 0.3);

  // hip interval of the torso outside the limits: the executable value nearest to the range
  in.previous_step_position_change = Vec2::Zero();
  in.hip_accel_min = Vec2(20.0, -40.0);
  in.hip_accel_max = Vec2(30.0, -35.0);
  f.set_input(in);
  EXPECT_DOUBLE_EQ(bound(f, 0, kHipRoll).lo, L.hip_accel_max[0]);
  EXPECT_DOUBLE_EQ(bound(f, 0, kHipRoll).hi, L.hip_accel_max[0]);
  EXPECT_DOUBLE_EQ(bound(f, 0, kHipPitch).lo, -L.hip_accel_max[1]);
  EXPECT_DOUBLE_EQ(bound(f, 0, kHipPitch).hi, -L.hip_accel_max[1]);

  // the final phase has no step time to change, and its foothold is fixed
  RandomProblem last = test::walk_problem(9, 0.6, H, D);  // phases 9 (last single support) and 10 (final)
  f.set_input(last.in);
  for (int i = 0; i < H; ++i) {
    if (last.horizon.phase[static_cast<size_t>(i)] != 10) continue;
    EXPECT_EQ(bound(f, i, kTime).lo, 0.0) << "stage " << i;
    EXPECT_EQ(bound(f, i, kTime).hi, 0.0) << "stage " << i;
    EXPECT_EQ(bound(f, i, kStepX).lo, 0.0);
    EXPECT_EQ(bound(f, i, kStepY).hi, 0.0);
  }
}

// Double support: the centre of pressure can be anywhere between the feet, so the current stage's
// control ZMP spans the support region, also for a point foot; single support keeps foot and region.
TEST(NmpcFormulation, DoubleSupportControlZmpSpansTheSupportRegion) {
  for (const double half_foot : {0.09, 0.0}) {
    NmpcParameters p = consistent_params(10);
    p.limits.zmp_offset_max = Vec2(half_foot, half_foot);
    NmpcFormulation f(p);
    RandomProblem pb = test::walk_problem(0, 0.3, 10, p.stage_time);  // initial double support
    pb.in.double_support = true;
    pb.in.zmp_offset_min = Vec2(-0.09 - half_foot, -0.11 - half_foot);
    pb.in.zmp_offset_max = Vec2(0.02 + half_foot, 0.11 + half_foot);
    f.set_input(pb.in);
    for (int a = 0; a < 2; ++a) {
      const Box b = bound(f, 0, kZmpX + a);
      EXPECT_EQ(b.lo, pb.in.zmp_offset_min[a]) << "foot " << half_foot << " axis " << a;
      EXPECT_EQ(b.hi, pb.in.zmp_offset_max[a]) << "foot " << half_foot << " axis " << a;
    }
    pb.in.double_support = false;  // the same region in single support: the foot limits it
    f.set_input(pb.in);
    EXPECT_EQ(bound(f, 0, kZmpY).hi, std::min(half_foot, pb.in.zmp_offset_max.y()));
    p.disable_ankle = true;  // the ablation keeps p_c = 0 in double support too
    NmpcFormulation off(p);
    pb.in.double_support = true;
    off.set_input(pb.in);
    EXPECT_EQ(bound(off, 0, kZmpX).lo, 0.0);
    EXPECT_EQ(bound(off, 0, kZmpX).hi, 0.0);
  }
}

TEST(NmpcFormulation, BoundsReferenceVariant) {
  const NmpcParameters p = reference_params();
  const NmpcLimits& L = p.limits;
  NmpcFormulation f(p);
  const int H = f.horizon();
  const double D = p.stage_time;
  RandomProblem pb = test::walk_problem(3, 0.6, H, D);
  ControllerInput& in = pb.in;
  in.control_period = 0.001;
  in.zmp_offset_min = Vec2(-0.02, -0.1);
  in.zmp_offset_max = Vec2(0.05, 0.03);
  in.hip_accel_min = Vec2(-3.0, -30.0);
  in.hip_accel_max = Vec2(2.0, 30.0);
  in.previous_step_position_change = Vec2(0.05, -0.1);
  in.step_adjustable = false;  // ignored by the reference variant
  f.set_input(in);
  for (int i = 0; i < H; ++i) {
    for (int a = 0; a < 2; ++a) {
      // (8): the foot only (no support-region intersection)
      EXPECT_DOUBLE_EQ(bound(f, i, kZmpX + a).lo, -L.zmp_offset_max[a]);
      EXPECT_DOUBLE_EQ(bound(f, i, kZmpX + a).hi, L.zmp_offset_max[a]);
      // (11)/(12) as the released code: stage i gets (i+1) Delta, stage 0 one control period
      // (min(tick, Delta)), on every stage of the horizon
      const double reach = L.foot_speed_max[a] * (i == 0 ? std::min(in.control_period, D) : (i + 1) * D);
      const double prev = in.previous_step_position_change[a];
      EXPECT_NEAR(bound(f, i, kStepX + a).lo, std::max(-L.step_position_change_max[a], prev - reach), 1e-15) << i;
      EXPECT_NEAR(bound(f, i, kStepX + a).hi, std::min(L.step_position_change_max[a], prev + reach), 1e-15) << i;
      // (9) hip: +-max on every stage
      EXPECT_DOUBLE_EQ(bound(f, i, kHipRoll + a).lo, -L.hip_accel_max[a]);
      EXPECT_DOUBLE_EQ(bound(f, i, kHipRoll + a).hi, L.hip_accel_max[a]);
    }
    // (10): [min, max] without the stage-time condition
    EXPECT_DOUBLE_EQ(bound(f, i, kTime).lo, L.step_time_change_min);
    EXPECT_DOUBLE_EQ(bound(f, i, kTime).hi, L.step_time_change_max);
  }
  EXPECT_NEAR(bound(f, 0, kStepX).hi, 0.05 + 0.0007, 1e-15);
  EXPECT_NEAR(bound(f, 1, kStepX).hi, 0.05 + 0.7 * 2 * 0.025, 1e-15);
}

TEST(NmpcFormulation, DisableSwitchesZeroTheBounds) {
  for (const bool consistent : {true, false}) {
    for (int which = 0; which < 4; ++which) {
      NmpcParameters p = consistent ? consistent_params() : reference_params();
      p.disable_ankle = which == 0;
      p.disable_hip = which == 1;
      p.disable_step_position = which == 2;
      p.disable_step_timing = which == 3;
      NmpcFormulation f(p);
      RandomProblem pb = test::walk_problem(3, 0.3, f.horizon(), p.stage_time);
      pb.in.hip_accel_min = Vec2(-5.0, -5.0);
      pb.in.hip_accel_max = Vec2(5.0, 5.0);
      f.set_input(pb.in);
      const int ks[4][2] = {{kZmpX, kZmpY}, {kHipRoll, kHipPitch}, {kStepX, kStepY}, {kTime, kTime}};
      for (int i = 0; i < f.horizon(); ++i) {
        for (int j = 0; j < 2; ++j) {
          EXPECT_EQ(bound(f, i, ks[which][j]).lo, 0.0) << consistent << " switch " << which << " stage " << i;
          EXPECT_EQ(bound(f, i, ks[which][j]).hi, 0.0) << consistent << " switch " << which << " stage " << i;
        }
        // the other strategies keep a non-empty range (stage 0 of the step position is rate
        // limited around the previous delta u, which is not zero here)
        for (int other = 0; other < 4; ++other) {
          if (other == which) continue;
          EXPECT_LT(bound(f, i, ks[other][0]).lo, bound(f, i, ks[other][0]).hi)
              << consistent << " switch " << which << " other " << other << " stage " << i;
        }
      }
    }
  }
}

// ------------------------------------------------------------------------------------------------
// (f) Frame (in)dependence of the stage data: shift xi_ref, footholds, support foot by (+1, +0.5).
TEST(NmpcFormulation, ConsistentStageDataAreTranslationInvariantReferenceIsNot) {
  const Vec2 shift(1.0, 0.5);
  for (const bool consistent : {true, false}) {
    const NmpcParameters p = consistent ? consistent_params() : reference_params();
    NmpcFormulation f0(p), f1(p);
    const RandomProblem a = test::walk_problem(3, 0.45, f0.horizon(), p.stage_time);
    const RandomProblem b = test::walk_problem(3, 0.45, f0.horizon(), p.stage_time, 11, shift);
    EXPECT_LT((b.in.support_foot - a.in.support_foot - shift).cwiseAbs().maxCoeff(), 1e-15);
    f0.set_input(a.in);
    f1.set_input(b.in);
    double dr = 0.0, dE = 0.0, dshift = 0.0;
    for (int i = 0; i < f0.horizon(); ++i) {
      dr = std::max(dr, (f1.dcm_ref_lever(i) - f0.dcm_ref_lever(i)).cwiseAbs().maxCoeff());
      dshift = std::max(dshift, (f1.dcm_ref_lever(i) - f0.dcm_ref_lever(i) - shift).cwiseAbs().maxCoeff());
      dE = std::max(dE, std::abs(f1.time_lever(i) - f0.time_lever(i)));
    }
    const double dlb = (f1.lower() - f0.lower()).cwiseAbs().maxCoeff();
    const double dub = (f1.upper() - f0.upper()).cwiseAbs().maxCoeff();
    EXPECT_EQ(dE, 0.0);
    EXPECT_EQ(dlb, 0.0);
    EXPECT_EQ(dub, 0.0);
    EXPECT_EQ(f1.initial_error(), f0.initial_error());
    if (consistent) {
      EXPECT_LT(dr, 1e-14);  // r_i = xi_ref,i - u_i
    } else {
      EXPECT_LT(dshift, 1e-14);  // r_i = xi_ref,i (world frame): moves with the shift
      EXPECT_GT(dr, 0.4);
    }
    // and so the condensed sub-QP (at the same linearisation point)
    DenseQp q0(f0.reduced_variables(), 0, 0), q1(f1.reduced_variables(), 0, 0);
    std::mt19937 rng(36);
    const Eigen::VectorXd v = test::random_point(rng, f0.horizon());
    CondensedQpBuilder(f0).fill(f0, v, q0);
    CondensedQpBuilder(f1).fill(f1, v, q1);
    const double dH = (q1.H - q0.H).cwiseAbs().maxCoeff() / q0.H.cwiseAbs().maxCoeff();
    const double dg = (q1.g - q0.g).cwiseAbs().maxCoeff() / (1.0 + q0.g.cwiseAbs().maxCoeff());
    std::cout << "[ translation ] " << (consistent ? "consistent" : "reference") << ": max |delta r_i| " << dr
              << ", condensed QP relative change: H " << dH << ", g " << dg << "\n";
    if (consistent) {
      EXPECT_LT(dH, 1e-12);
      EXPECT_LT(dg, 1e-12);
    } else {
      EXPECT_GT(dH + dg, 1e-3);
    }
  }
}

}  // namespace

namespace {

// ------------------------------------------------------------------------------------------------
// Terminal capture condition (docs/formulation.md §8): the bound b_cap is the edge of the offsets
// that later steps (delta u_max each, steps shortened to T + dT_min) and the ankle (c_max) keep
// bounded, and the term pulls the last stage's end-of-step offset towards it.
TEST(NmpcFormulation, TerminalCaptureBoundIsTheEdgeOfTheRecoverableOffsets) {
  NmpcParameters p = consistent_params(15);
  p.terminal_capture = true;
  NmpcFormulation f(p);
  RandomProblem pb = test::walk_problem(3, 0.2, 15, p.stage_time);
  f.set_input(pb.in);
  const Vec2 b = f.terminal_bound();
  const double T = 0.7 + p.limits.step_time_change_min, g = std::exp(p.omega * T);
  for (int a = 0; a < 2; ++a) {
    const double c = p.limits.zmp_offset_max[a], du = p.limits.step_position_change_max[a];
    // the offset after each later step with every strategy at its limit: e' = g (e - c) + c - du
    auto after = [&](double e0, int steps) {
      double e = e0;
      for (int k = 0; k < steps; ++k) e = g * (e - c) + c - du;
      return e;
    };
    EXPECT_LT(std::abs(after(b[a] * (1.0 - 1e-9), 8)), 1.0) << "axis " << a;  // stays bounded
    EXPECT_GT(after(b[a] * (1.0 + 1e-3), 8), 1.0) << "axis " << a;            // runs away
    EXPECT_GT(b[a], c);
  }
  // the final phase follows the last stage: no more steps, the ankle alone
  RandomProblem late = test::walk_problem(9, 0.5, 15, p.stage_time);
  f.set_input(late.in);
  EXPECT_DOUBLE_EQ(f.terminal_bound().x(), p.limits.zmp_offset_max.x());
  EXPECT_DOUBLE_EQ(f.terminal_bound().y(), p.limits.zmp_offset_max.y());
  // off (and in the reference variant): no bound, no term
  NmpcParameters off = consistent_params(15);
  NmpcFormulation g_off(off);
  g_off.set_input(pb.in);
  EXPECT_EQ(g_off.terminal_weight(), 0.0);
  NmpcParameters ref = reference_params(15);
  ref.terminal_capture = true;
  EXPECT_EQ(NmpcFormulation(ref).terminal_weight(), 0.0);
}

TEST(NmpcFormulation, TerminalCaptureTermPullsTheLastOffsetIntoTheBound) {
  const int H = 15;
  auto last_excess = [&](bool on, double& db_out) {
    NmpcParameters p = consistent_params(H);
    p.terminal_capture = on;
    NmpcFormulation f(p);
    RandomProblem pb = test::walk_problem(3, 0.1, H, p.stage_time);
    pb.in.dcm_error = Vec2(0.0, 0.18);  // a lateral error just beyond what the plan keeps inside b_cap without the term
    f.set_input(pb.in);
    NmpcParameters pon = p;
    pon.terminal_capture = true;
    NmpcFormulation fb(pon);
    fb.set_input(pb.in);
    // a few SQP iterations of the stage-wise sub-QP from the zero plan
    Eigen::VectorXd v = Eigen::VectorXd::Zero(f.variables()), w(f.variables()), z(f.reduced_variables());
    NmpcStageQp stage;
    RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon> riccati;
    for (int it = 0; it < 8; ++it) {
      f.fill_stagewise(v, stage);
      riccati.reset();
      EXPECT_EQ(riccati.solve(stage, 1000, false), StagewiseStatus::kSolved);
      for (int i = 0; i < H; ++i) z.segment<kReducedStageSize>(kReducedStageSize * i) = riccati.u(i);
      f.expand(z, v, w);
      v = w;
    }
    db_out = v[NmpcFormulation::index(H - 1, kOffsetY)];
    return std::max(std::abs(db_out) - fb.terminal_bound().y(), 0.0);
  };
  double db_off = 0.0, db_on = 0.0;
  const double off = last_excess(false, db_off), on = last_excess(true, db_on);
  std::cout << "[ terminal capture ] last-stage delta_b_y: off " << db_off << " m, on " << db_on
            << " m; excess over b_cap: off " << off << " m, on " << on << " m\n";
  EXPECT_GT(off, 0.01);      // the case needs the term
  EXPECT_LT(on, 0.5 * off);  // and the term removes most of the excess (0.023 -> 0.006 m when measured)
}

// delta u in the landing foot's axes: with swing_yaw = phi the current phase's delta u variables are
// R(phi)^T delta u, bounded by the box and the foot-speed reach around R(phi)^T delta u_prev; the
// command is R(phi) delta u'; phi = 0 gives the stance axes exactly (the straight walk).
TEST(NmpcFormulation, StepChangeBoxIsInTheLandingFootsAxes) {
  NmpcParameters p = consistent_params(15);
  NmpcFormulation f(p);
  RandomProblem pb = test::walk_problem(3, 0.5, 15, p.stage_time);  // stages 0-7 in the current step
  pb.in.previous_step_position_change = Vec2(0.05, 0.02);
  const double phi = 0.3;
  pb.in.swing_yaw = phi;
  f.set_input(pb.in);
  const Vec2 prev = pb.in.previous_step_position_change;
  const Vec2 prev_l(std::cos(phi) * prev.x() + std::sin(phi) * prev.y(), -std::sin(phi) * prev.x() + std::cos(phi) * prev.y());
  for (int i : {0, 1, 5}) {
    const double reach_t = i == 0 ? pb.in.control_period : i * p.stage_time;
    for (int a = 0; a < 2; ++a) {
      const double m = p.limits.step_position_change_max[a], reach = p.limits.foot_speed_max[a] * reach_t;
      EXPECT_NEAR(f.lower()[NmpcFormulation::index(i, kStepX + a)], std::max(-m, prev_l[a] - reach), 1e-15);
      EXPECT_NEAR(f.upper()[NmpcFormulation::index(i, kStepX + a)], std::min(m, prev_l[a] + reach), 1e-15);
    }
    EXPECT_TRUE(f.step_rotated(i));
    const Vec2 u(0.1, -0.07);
    const Vec2 back = f.step_in_swing_axes(i, f.step_in_input_axes(i, u));
    EXPECT_NEAR((back - u).norm(), 0.0, 1e-15);
    EXPECT_NEAR(f.step_in_input_axes(i, u).x(), std::cos(phi) * u.x() - std::sin(phi) * u.y(), 1e-15);
  }
  // a stage of the next phase keeps the stance axes; phi = 0: no rotation anywhere
  int later = -1;
  for (int i = 0; i < 15; ++i)
    if (pb.horizon.phase[static_cast<size_t>(i)] != pb.in.phase) later = later < 0 ? i : later;
  ASSERT_GE(later, 0);
  EXPECT_FALSE(f.step_rotated(later));
  pb.in.swing_yaw = 0.0;
  f.set_input(pb.in);
  for (int i = 0; i < 15; ++i) EXPECT_FALSE(f.step_rotated(i));
  // the ablation step_box_in_stance_axes keeps the stance axes whatever the landing heading
  NmpcParameters q = p;
  q.step_box_in_stance_axes = true;
  NmpcFormulation g(q);
  pb.in.swing_yaw = phi;
  g.set_input(pb.in);
  for (int i = 0; i < 15; ++i) EXPECT_FALSE(g.step_rotated(i));
}

// The dense active set releases every bound whose multiplier has the wrong sign at once: a warm
// start from a working set that is wrong everywhere needs a few iterations, not one per bound.
TEST(BoxQpRelease, AWrongWarmStartWorkingSetIsLeftInFewIterations) {
  const int n = 120;
  DenseQp qp(n, 0, 0);
  qp.H = Eigen::MatrixXd::Identity(n, n);
  for (int i = 0; i + 1 < n; ++i) qp.H(i, i + 1) = qp.H(i + 1, i) = 0.3;  // diagonally dominant, SPD
  qp.lb.setConstant(-1.0);
  qp.ub.setConstant(1.0);
  qp.g.setConstant(0.5);  // the optimum is inside the box for every variable
  BoxQpSolver box(n);
  QpSolution s(n, 0, 0);
  QpSettings settings;
  settings.warm_start = false;
  qp.g.setConstant(-5.0);  // first: everything at its upper bound
  ASSERT_EQ(box.solve(qp, s, settings), QpStatus::kSolved);
  for (int i = 0; i < n; ++i) ASSERT_EQ(box.working_set()[static_cast<size_t>(i)], 1);
  qp.g.setConstant(0.5);  // now every bound's multiplier has the wrong sign
  settings.warm_start = true;
  settings.max_iterations = 10;
  EXPECT_EQ(box.solve(qp, s, settings), QpStatus::kSolved);
  EXPECT_LE(s.iterations, 3);
  const Eigen::VectorXd x = qp.H.ldlt().solve(-qp.g);
  EXPECT_LT((s.x - x).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Multi-step lookahead (NmpcParameters::lookahead_steps, docs/formulation.md §10).

namespace {
NmpcParameters lookahead_params(int H, int N) {
  NmpcParameters p = consistent_params(H);
  p.lookahead_steps = N;
  return p;
}

/// delta_b and delta_b^j of v made consistent with the relations (residual 0): the stage rows first,
/// then the later steps in order (each is linear in its own delta_b with coefficient 1).
void close_offsets(const NmpcFormulation& f, Eigen::VectorXd& v) {
  Eigen::VectorXd F(f.equalities());
  const int H = f.horizon(), N = f.lookahead();
  for (int pass = 0; pass <= N; ++pass) {
    f.residual(v, F);
    for (int i = 0; i < H; ++i)
      for (int a = 0; a < 2; ++a) {
        if (pass == 0) v[kStageSize * i + kOffsetX + a] -= F[4 * i + 2 + a];
        else v[f.lookahead_index(i, pass - 1, kLOffsetX + a)] -= F[4 * H + 2 * (N * i + pass - 1) + a];
      }
  }
}
}  // namespace

// The chained relation is the closed-form LIPFM over the current step and the next two: stage 0's
// CMP offset held to the (adapted) end of the current step, then each later step's CMP on its moved
// foothold for its adapted duration; delta_u^j + delta_b^j equals the simulated DCM at the end of
// later step j minus the reference's (the closed form with the CMP on the nominal footholds).
TEST(NmpcFormulation, LookaheadChainIsTheClosedFormOverTheLaterSteps) {
  std::mt19937 rng(131);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  NmpcFormulation f(lookahead_params(15, 2));
  double worst = 0.0;
  int checked = 0;
  for (int rep = 0; rep < 200; ++rep) {
    const double t_s = 0.05 + 0.6 * 0.5 * (U(rng) + 1.0);
    RandomProblem pb = test::walk_problem(2 + rep % 3, t_s, 15, 0.025);
    pb.in.dcm_error = Vec2(0.1 * U(rng), 0.1 * U(rng));
    f.set_input(pb.in);
    ASSERT_TRUE(f.lookahead_valid(0, 0) && f.lookahead_valid(0, 1));
    Eigen::VectorXd v = test::random_point_lookahead(rng, f);
    close_offsets(f, v);
    const HorizonReference& h = pb.horizon;
    const Vec2 c(v[kZmpX] + f.parameters().cmp_per_hip_accel[1] * v[kHipPitch],
                 v[kZmpY] + f.parameters().cmp_per_hip_accel[0] * v[kHipRoll]);
    const double T = h.step_duration[0], dT = v[kTime];
    const Vec2 u0 = h.foothold[0];
    const Vec2 xi_ref = h.dcm[0];
    // current step: the CMP at u0 + c until T + dT
    Vec2 xi = u0 + c + (xi_ref + pb.in.dcm_error - u0 - c) * std::exp(kOmega * (T + dT - t_s));
    Vec2 xi_nominal = u0 + (xi_ref - u0) * std::exp(kOmega * (T - t_s));  // the reference at T
    Vec2 du_prev = v.segment<2>(kStepX);
    for (int j = 0; j < 2; ++j) {
      const Vec2 foot = h.phase_foothold[static_cast<size_t>(j + 1)];
      const double Tj = h.phase_duration[static_cast<size_t>(j + 1)], dTj = v[f.lookahead_index(0, j, kLTime)];
      xi = foot + du_prev + (xi - foot - du_prev) * std::exp(kOmega * (Tj + dTj));
      xi_nominal = foot + (xi_nominal - foot) * std::exp(kOmega * Tj);
      const Vec2 du = v.segment<2>(f.lookahead_index(0, j, kLStepX));
      const Vec2 db = v.segment<2>(f.lookahead_index(0, j, kLOffsetX));
      worst = std::max(worst, (du + db - (xi - xi_nominal)).cwiseAbs().maxCoeff());
      du_prev = du;
      ++checked;
    }
  }
  std::cout << "[ lookahead chain ] " << checked << " later steps: max |du + db - (xi - xi_ref)| " << worst << " m\n";
  EXPECT_LT(worst, 1e-12);
}

// Jacobians of the chained rows (fill_equalities) against central differences of residual(), and
// b = A(v) v - F(v).
TEST(NmpcFormulation, LookaheadJacobiansMatchCentralDifferences) {
  std::mt19937 rng(132);
  for (const int N : {1, 2}) {
    NmpcFormulation f(lookahead_params(15, N));
    const int n = f.variables(), m = f.equalities(), H = f.horizon();
    DenseQp qp(n, m, 0);
    double worst = 0.0, worst_b = 0.0;
    for (int rep = 0; rep < 4; ++rep) {
      RandomProblem pb = rep % 2 == 0 ? test::random_problem(rng, H, 0.025) : test::walk_problem(3, 0.5, H, 0.025);
      pb.in.swing_yaw = 0.2 * rep - 0.3;
      f.set_input(pb.in);
      const Eigen::VectorXd v = test::random_point_lookahead(rng, f, rep == 0 ? 0.0 : 1.0);
      f.fill_equalities(v, qp);
      Eigen::VectorXd F(m), Fp(m), Fm(m);
      f.residual(v, F);
      worst_b = std::max(worst_b, (qp.A * v - F - qp.b).cwiseAbs().maxCoeff() / (1.0 + qp.b.cwiseAbs().maxCoeff()));
      for (int j = 0; j < n; ++j) {
        const double hh = 1e-6 * std::max(1.0, std::abs(v[j]));
        Eigen::VectorXd vp = v, vm = v;
        vp[j] += hh;
        vm[j] -= hh;
        f.residual(vp, Fp);
        f.residual(vm, Fm);
        for (int r = 4 * H; r < m; ++r) {
          const double fd = (Fp[r] - Fm[r]) / (2.0 * hh);
          const double err = std::abs(fd - qp.A(r, j)) / std::max(1.0, std::abs(qp.A(r, j)));
          worst = std::max(worst, err);
        }
      }
    }
    std::cout << "[ lookahead jacobian ] N " << N << ": max relative error " << worst << ", max |A v - F - b| " << worst_b
              << "\n";
    EXPECT_LT(worst, 1e-6);
    EXPECT_LT(worst_b, 1e-13);
  }
}

// Condensed = stage-wise = full with the lookahead: the condensed box QP (dense active set), the
// stage-wise QP (Riccati, 13 inputs per stage) and the full QP (ProxQP, 1e-12) give the same iterate.
TEST(NmpcFormulation, LookaheadCondensedAndStagewiseEqualFullSubQp) {
  std::mt19937 rng(133);
  // 1e-6 m, not the 1e-7 of the formulation without the lookahead: the full layout holds the later
  // steps' delta_b^j, which carry the inputs' round-off amplified by E^j e^{omega dT} (up to 12.8 per
  // step of 0.7 s); measured worst: 1.0e-7 (condensed), 1.5e-8 (stage-wise)
  constexpr double kLaterTol = 1e-6;
  double worst_condensed = 0.0, worst_stagewise = 0.0, worst_cs = 0.0;
  int problems = 0, planned = 0, active_later = 0, chain_active = 0, prox_capped = 0;
  for (const int N : {1, 2})
    // plain, return PD + swing yaw, terminal capture on all stages; the slack options: at the chain's end,
    // normalised, both (with the return PD, swing yaw and the capture term); the chain-end capture condition
    // on every stage (6: with the later steps' ankles in its bound, at the end and normalised; 7: without,
    // a tight bound)
    for (const int variant : {0, 1, 2, 3, 4, 5, 6, 7})
      for (const int H : {15, 6}) {
        if (variant >= 3 && H == 15 && variant != 5) continue;  // the options: H = 6 (and 15 for 5)
        NmpcParameters p = lookahead_params(H, N);
        p.lookahead_slack_at_end = variant == 3 || variant == 5 || variant == 6;
        p.lookahead_slack_normalised = variant == 4 || variant == 5 || variant == 6;
        if (variant >= 6) {
          p.lookahead_capture = true;
          p.lookahead_capture_ankles = variant == 6;
          p.terminal_capture_stages = H;
        }
        if (variant >= 1) {
          p.return_kp = 6.0;
          p.return_kd = 4.0;
        }
        if (variant == 2 || variant == 5) {
          p.terminal_capture = true;
          p.terminal_capture_stages = H;
        }
        NmpcFormulation f(p);
        DenseQp full(f.variables(), f.equalities(), 0), reduced(f.reduced_variables(), 0, 0);
        NmpcStageQp base;
        NmpcLookaheadStageQp stage;
        RiccatiBoxQpSolver<2, kLookaheadStageSize, kMaxHorizon> riccati;
        BoxQpSolver box(reduced.n);
        QpSolution sb(reduced.n, 0, 0);
        Eigen::VectorXd w_condensed(f.variables()), w_stagewise(f.variables()), z(f.reduced_variables());
        for (int rep = 0; rep < 5; ++rep) {
          RandomProblem pb = rep == 0 ? test::walk_problem(3, 0.55, H, p.stage_time)
                                      : (rep == 1 ? test::walk_problem(2, 0.1, H, p.stage_time)
                                                  : test::random_problem(rng, H, p.stage_time));
          if (rep == 1) pb.in.dcm_error = Vec2(0.25, -0.15);  // a large push: many bounds active
          if (variant >= 1) {
            pb.in.swing_yaw = 0.15 * (rep % 3) - 0.1;
            pb.in.torso_angle = Vec2(0.3, -0.2);
            pb.in.torso_velocity = Vec2(0.5, 0.1);
          }
          f.set_input(pb.in);
          for (int i = 0; i < H; ++i)
            for (int j = 0; j < N; ++j) planned += f.lookahead_valid(i, j);
          const Eigen::VectorXd v = rep == 0 ? Eigen::VectorXd::Zero(f.variables()) : test::random_point_lookahead(rng, f);
          for (int i = 0; i < H; ++i)
            for (int a = 0; a < 2; ++a) {
              double s_cap = 0.0;
              chain_active += f.chain_capture_target(v, i, a, s_cap);
            }
          f.fill_cost(full);
          f.fill_bounds(full);
          f.fill_equalities(v, full);
          f.fill_terminal_cost(v, full);
          ProxQpBackend prox(full.n, full.n_eq, 0);
          QpSolution sp(full.n, full.n_eq, 0);
          QpSettings tight;
          tight.tolerance = 1e-12;
          tight.max_iterations = 1000;
          const QpStatus ps = prox.solve(full, sp, tight);
          ASSERT_TRUE(ps == QpStatus::kSolved || ps == QpStatus::kIterationCap) << to_string(ps);

          CondensedQpBuilder(f).fill(f, v, reduced);
          box.reset();
          QpSettings many;
          many.max_iterations = 5000;
          ASSERT_EQ(box.solve(reduced, sb, many), QpStatus::kSolved);
          f.expand(sb.x, v, w_condensed);

          f.fill_stagewise(v, base);
          stage.horizon = base.horizon;
          stage.x0 = base.x0;
          stage.QN = base.QN;
          stage.qN = base.qN;
          for (int i = 0; i < H; ++i) f.fill_stagewise_lookahead(v, i, base, stage);
          riccati.reset();
          ASSERT_EQ(riccati.solve(stage, 1000, false), StagewiseStatus::kSolved);
          for (int i = 0; i < H; ++i) {
            z.segment<kReducedStageSize>(kReducedStageSize * i) = riccati.u(i).head<kReducedStageSize>();
            for (int j = 0; j < N; ++j)
              for (int q = 0; q < kLookaheadReducedSize; ++q)
                z[f.reduced_lookahead_index(i, j, q)] = riccati.u(i)[kReducedStageSize + kLookaheadReducedSize * j + q];
          }
          f.expand(z, v, w_stagewise);

          const double dc = (w_condensed - sp.x).cwiseAbs().maxCoeff();
          const double ds = (w_stagewise - sp.x).cwiseAbs().maxCoeff();
          const double dcs = (w_condensed - w_stagewise).cwiseAbs().maxCoeff();
          worst_cs = std::max(worst_cs, dcs);
          // capture rows: 1e-5 (W_cap on delta b^n, whose entries carry E^1 E^2 ~ 164 times the inputs' round-off)
          const double tol = variant >= 6 ? 1e-5 : kLaterTol;
          EXPECT_LT(dcs, tol) << "N " << N << " variant " << variant << " H " << H << " rep " << rep;
          EXPECT_LT(qp_constraint_violation(full, w_condensed), 1e-12);
          if (variant >= 6 && ps != QpStatus::kSolved) {
            // The chain-end capture rows put W_cap = 1e5 on delta b^n (E^1 ... E^n times the stage's inputs):
            // ProxQP at 1e-12 stops at its 1000-iteration cap on most of these random sub-QPs (measured 27 of 30
            // in a run with variant 6 also at H = 15, up to 0.05 infeasible). There the condensed solution (feasible to 1e-12, equal to the stage-wise
            // one, checked above) must be at least as good in the full QP's objective to 1e-6 relative (ProxQP's
            // capped iterate, 3e-9 infeasible, measured 1.4e-7 below it at most).
            auto obj = [&](const Eigen::VectorXd& x) { return 0.5 * x.dot(full.H * x) + full.g.dot(x); };
            const bool prox_infeasible = qp_constraint_violation(full, sp.x) > 1e-8;
            EXPECT_TRUE(prox_infeasible || obj(w_condensed) <= obj(sp.x) + 1e-6 * std::abs(obj(sp.x)))
                << "N " << N << " variant " << variant << " H " << H << " rep " << rep << ": objective "
                << obj(w_condensed) << " vs ProxQP " << obj(sp.x) << " (violation " << qp_constraint_violation(full, sp.x)
                << ")";
            ++prox_capped;
          } else {
            worst_condensed = std::max(worst_condensed, dc);
            worst_stagewise = std::max(worst_stagewise, ds);
            EXPECT_LT(dc, tol) << "N " << N << " variant " << variant << " H " << H << " rep " << rep;
            EXPECT_LT(ds, tol) << "N " << N << " variant " << variant << " H " << H << " rep " << rep;
          }
          for (int i = 0; i < H; ++i)
            for (int j = 0; j < N; ++j)
              for (int q = 0; q < kLookaheadReducedSize; ++q) {
                const int k = f.reduced_lookahead_index(i, j, q);
                if (reduced.lb[k] < reduced.ub[k] && (sb.x[k] == reduced.lb[k] || sb.x[k] == reduced.ub[k])) ++active_later;
              }
          ++problems;
        }
      }
  std::cout << "[ lookahead condensed = full ] " << problems << " sub-QPs, " << planned << " planned later steps, "
            << active_later << " active later-step bounds: max |condensed - full| " << worst_condensed
            << ", max |stage-wise - full| " << worst_stagewise << ", max |condensed - stage-wise| " << worst_cs
            << ", chain-end capture rows active " << chain_active << " (ProxQP at its cap on " << prox_capped
            << " of the capture sub-QPs)\n";
  EXPECT_GT(planned, 100);
  EXPECT_GT(chain_active, 20);  // the chain-end capture condition is part of the comparison
  EXPECT_GT(active_later, 5);  // the later steps' bounds are part of the comparison
}

// The slack weights of the lookahead_slack_* options (docs/formulation.md §10): off, w_db everywhere; at the
// chain's end, w_db only on the last planned delta b^j (the stage's own delta b keeps it where nothing is
// planned); normalised, w_db / (E^1..E^j)^2. cost() uses them (checked against the weighted squares).
TEST(NmpcFormulation, LookaheadSlackWeights) {
  std::mt19937 rng(134);
  for (const int N : {1, 2})
    for (const int option : {0, 1, 2, 3}) {
      NmpcParameters p = lookahead_params(15, N);
      p.lookahead_slack_at_end = option & 1;
      p.lookahead_slack_normalised = option & 2;
      NmpcFormulation f(p);
      int checked_end = 0, checked_unplanned = 0;
      for (const int phase : {2, 7, 8, 9}) {  // phase 8: one later step planned, 9: none (11-phase walk)
        RandomProblem pb = test::walk_problem(phase, 0.45, 15, 0.025);
        f.set_input(pb.in);
        const Eigen::VectorXd v = test::random_point_lookahead(rng, f);
        double expected = 0.0;
        for (int i = 0; i < 15; ++i) {
          int count = 0;
          while (count < N && f.lookahead_valid(i, count)) ++count;
          for (int a = 0; a < 2; ++a) {
            const double wdb = p.weights.dcm_offset[a];
            const double own = (p.lookahead_slack_at_end && count > 0) ? 0.0 : wdb;
            EXPECT_EQ(f.offset_weight(i, a), own);
            checked_unplanned += count == 0;
            double growth = 1.0;
            for (int j = 0; j < N; ++j) {
              double wj = wdb;
              if (j < count) {
                growth *= f.lookahead_growth(i, j);
                if (p.lookahead_slack_normalised) wj /= growth * growth;
                if (p.lookahead_slack_at_end && j < count - 1) wj = 0.0;
                checked_end += p.lookahead_slack_at_end && j == count - 1;
              }
              EXPECT_NEAR(f.later_offset_weight(i, j, a), wj, 1e-15 * wdb);
              const double db = v[f.lookahead_index(i, j, kLOffsetX + a)];
              expected += wj * db * db;
            }
            const double db = v[kStageSize * i + kOffsetX + a];
            expected += own * db * db;
          }
        }
        // cost() = the other terms (the options off) + the delta b terms above
        NmpcParameters q = p;
        q.lookahead_slack_at_end = q.lookahead_slack_normalised = false;
        NmpcFormulation g(q);
        g.set_input(pb.in);
        double plain_offsets = 0.0;
        for (int i = 0; i < 15; ++i)
          for (int a = 0; a < 2; ++a) {
            plain_offsets += q.weights.dcm_offset[a] * v[kStageSize * i + kOffsetX + a] * v[kStageSize * i + kOffsetX + a];
            for (int j = 0; j < N; ++j) {
              const double db = v[g.lookahead_index(i, j, kLOffsetX + a)];
              plain_offsets += q.weights.dcm_offset[a] * db * db;
            }
          }
        EXPECT_NEAR(f.cost(v), g.cost(v) - plain_offsets + expected, 1e-9 * (1.0 + g.cost(v)));
      }
      if (p.lookahead_slack_at_end) {
        EXPECT_GT(checked_end, 0);
      }
      EXPECT_GT(checked_unplanned, 0);
    }
}

// Lookahead 0 is the formulation without it (same layout and sizes); later steps are planned only
// where a single-support step before the final phase follows, and their bounds are the documented ones.
TEST(NmpcFormulation, LookaheadStepsAndBounds) {
  NmpcFormulation f0(consistent_params(15)), f2(lookahead_params(15, 2));
  EXPECT_EQ(f0.variables(), kStageSize * 15);
  EXPECT_EQ(f2.variables(), (kStageSize + 2 * kLookaheadSize) * 15);
  EXPECT_EQ(f2.equalities(), (4 + 4) * 15);
  NmpcParameters pr = reference_params(15);
  pr.lookahead_steps = 1;
  EXPECT_NE(validate(pr).find("controller.lookahead_steps"), std::string::npos);
  NmpcParameters pbad = consistent_params(15);
  pbad.lookahead_steps = 3;
  EXPECT_EQ(validate(pbad), "controller.lookahead_steps: must be in [0, 2], got 3");
  // an 11-phase walk (phase 10 the final double support): in phase 8 only one later step is planned
  for (const int phase : {2, 8, 9}) {
    RandomProblem pb = test::walk_problem(phase, 0.2, 15, 0.025);
    f2.set_input(pb.in);
    EXPECT_EQ(f2.lookahead_valid(0, 0), phase + 1 <= 9);
    EXPECT_EQ(f2.lookahead_valid(0, 1), phase + 2 <= 9);
    if (f2.lookahead_valid(0, 0)) {
      // delta u^1 within +-du_max and the foot's reach over its shortest swing (0.7 - 0.2 s)
      EXPECT_DOUBLE_EQ(f2.upper()[f2.lookahead_index(0, 0, kLStepX)], std::min(0.3, 0.7 * 0.5));
      EXPECT_DOUBLE_EQ(f2.upper()[f2.lookahead_index(0, 0, kLStepY)], std::min(0.2, 0.6 * 0.5));
      EXPECT_DOUBLE_EQ(f2.lower()[f2.lookahead_index(0, 0, kLTime)], -0.2);
      EXPECT_DOUBLE_EQ(f2.upper()[f2.lookahead_index(0, 0, kLTime)], 0.0);
    } else {
      EXPECT_EQ(f2.upper()[f2.lookahead_index(0, 0, kLStepX)], 0.0);
      EXPECT_EQ(f2.lower()[f2.lookahead_index(0, 0, kLTime)], 0.0);
    }
  }
  // no phase table: nothing planned
  RandomProblem pb = test::walk_problem(2, 0.2, 15, 0.025);
  pb.horizon.phase_table_length = 0;
  f2.set_input(pb.in);
  EXPECT_FALSE(f2.lookahead_valid(0, 0));
}

// The per-call reuse in the Riccati sub-QP (docs/solver.md, "Second real-time pass"):
// fill_stagewise with constants_current on a QP filled for the same set_input() writes the same
// QP as a full fill at the new iterate, the relations it returns give expand() exactly the plan
// expand() computes itself, and set_input() changes input_generation().
TEST(NmpcFormulation, StageDataReuseAcrossSqpIterationsIsExact) {
  const int H = 15;
  for (bool capture : {false, true}) {
    NmpcParameters p = consistent_params(H);
    p.terminal_capture = capture;
    NmpcFormulation f(p);
    RandomProblem pb = test::walk_problem(3, 0.1, H, p.stage_time);
    pb.in.dcm_error = Vec2(0.05, 0.12);
    const unsigned long long g0 = f.input_generation();
    f.set_input(pb.in);
    EXPECT_NE(f.input_generation(), g0);
    Eigen::VectorXd v = Eigen::VectorXd::Zero(f.variables()), w(f.variables()), w_own(f.variables());
    Eigen::VectorXd z(f.reduced_variables());
    NmpcStageQp reused, full;
    StageRelations lin{};
    RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon> riccati;
    for (int it = 0; it < 4; ++it) {
      f.fill_stagewise(v, reused, &lin, it > 0);
      f.fill_stagewise(v, full);
      for (int i = 0; i < H; ++i) {
        const auto &a = reused.stage[static_cast<size_t>(i)], &b = full.stage[static_cast<size_t>(i)];
        EXPECT_TRUE(a.A == b.A && a.B == b.B && a.c == b.c && a.Q == b.Q && a.S == b.S && a.R == b.R && a.q == b.q &&
                    a.r == b.r && a.lb == b.lb && a.ub == b.ub)
            << "SQP iteration " << it << ", stage " << i;
      }
      EXPECT_TRUE(reused.QN == full.QN && reused.qN == full.qN && reused.x0 == full.x0);
      EXPECT_EQ(riccati.solve(full, 1000, it > 0), StagewiseStatus::kSolved);
      for (int i = 0; i < H; ++i) z.segment<kReducedStageSize>(kReducedStageSize * i) = riccati.u(i);
      f.expand(z, v, w, lin);
      f.expand(z, v, w_own);
      EXPECT_TRUE(w == w_own) << "SQP iteration " << it << ": max diff " << (w - w_own).cwiseAbs().maxCoeff();
      if (it == 0) {
        EXPECT_GT((w - v).cwiseAbs().maxCoeff(), 1e-6);  // the next fills are at a new iterate
      }
      v = w;
    }
  }
}

// The Riccati stage kernel (docs/solver.md, "the stage kernel"): the NMPC's solver (NU = 7, the
// masked layout on stages with >= 5 free inputs, the products with B's zero columns skipped) and the
// same sub-QPs padded with two inputs fixed at 0 (NU = 9: the compact layout on every stage, all of
// B) give the same solution, status and iteration count; a B entry outside the declared columns is
// refused by prepare().
TEST(RiccatiStageKernel, MaskedLayoutAndBColumnsEqualTheCompactLayout) {
  using Padded = StagewiseQp<2, kReducedStageSize + 2, kMaxHorizon>;
  std::mt19937 rng(71);
  double worst = 0.0;
  int solved = 0, iterations = 0, few_free = 0;
  for (const int H : {15, 30}) {
    const NmpcParameters p = consistent_params(H);
    NmpcFormulation f(p);
    NmpcStageQp qp;
    Padded big;
    auto masked = std::make_unique<RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon, kReducedDynamicsInputs>>();
    auto compact = std::make_unique<RiccatiBoxQpSolver<2, kReducedStageSize + 2, kMaxHorizon>>();
    for (int rep = 0; rep < 12; ++rep) {
      RandomProblem pb = test::random_problem(rng, H, p.stage_time);
      if (rep % 3 == 1) pb.in.dcm_error = Vec2(0.25, -0.15);  // a large push: many bounds active
      if (rep % 3 == 2) pb.in.dcm_error = Vec2(-0.2, 0.3);
      f.set_input(pb.in);
      const Eigen::VectorXd v = test::random_point(rng, H);
      f.fill_stagewise(v, qp);
      big.horizon = qp.horizon;
      big.x0 = qp.x0;
      big.QN = qp.QN;
      big.qN = qp.qN;
      for (int i = 0; i < H; ++i) {
        const auto& s = qp.stage[static_cast<size_t>(i)];
        auto& b = big.stage[static_cast<size_t>(i)];
        b.Q = s.Q;
        b.A = s.A;
        b.q = s.q;
        b.c = s.c;
        b.B.setZero();
        b.B.leftCols<kReducedStageSize>() = s.B;
        b.S.setZero();
        b.S.topRows<kReducedStageSize>() = s.S;
        b.R.setIdentity();
        b.R.topLeftCorner<kReducedStageSize, kReducedStageSize>() = s.R;
        b.r.setZero();
        b.r.head<kReducedStageSize>() = s.r;
        b.lb.setZero();
        b.ub.setZero();
        b.lb.head<kReducedStageSize>() = s.lb;
        b.ub.head<kReducedStageSize>() = s.ub;
      }
      const StagewiseStatus sm = masked->solve(qp, 200, false);
      const StagewiseStatus sc = compact->solve(big, 200, false);
      ASSERT_EQ(static_cast<int>(sm), static_cast<int>(sc)) << "H " << H << " rep " << rep;
      ASSERT_EQ(masked->iterations(), compact->iterations()) << "H " << H << " rep " << rep;
      if (sm == StagewiseStatus::kSolved) ++solved;
      iterations += masked->iterations();
      for (int i = 0; i < H; ++i) {
        int free = 0;
        for (int j = 0; j < kReducedStageSize; ++j) {
          free += masked->state(i, j) == 0 ? 1 : 0;
          worst = std::max(worst, std::abs(masked->u(i)[j] - compact->u(i)[j]) / (1.0 + std::abs(compact->u(i)[j])));
        }
        few_free += free < 5 ? 1 : 0;
      }
    }
    // B outside the declared columns (delta T's): refused by the NMPC's solver, solved by a general one
    qp.stage[3].B(0, kRTime) = 0.1;
    EXPECT_EQ(static_cast<int>(masked->solve(qp, 200, false)), static_cast<int>(StagewiseStatus::kFailed));
    RiccatiBoxQpSolver<2, kReducedStageSize, kMaxHorizon> general;
    EXPECT_EQ(static_cast<int>(general.solve(qp, 200, false)), static_cast<int>(StagewiseStatus::kSolved));
  }
  std::cout << "[ stage kernel ] " << solved << " of 24 sub-QPs solved, " << iterations << " QP iterations, " << few_free
            << " stages with < 5 free inputs at the optimum, max relative |masked - compact| " << worst << "\n";
  EXPECT_EQ(solved, 24);
  EXPECT_GT(iterations, 24);  // the working sets change: more than one subproblem per QP
  EXPECT_LT(worst, 1e-12);
}
