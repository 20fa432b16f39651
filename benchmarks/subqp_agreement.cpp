// The sub-QP agreement run (docs/benchmarks.md, "The 10^4-QP agreement run"): every sub-QP the
// NMPC solves while replaying the two recorded sets of benchmarks/replay_sets.hpp (reference and
// ceiling) at H = 15 and 30 (the controller's own sub-QPs, linearised at its own SQP iterates,
// warm-started as in the controller), taken from NmpcController::set_sub_qp_observer, solved again
// by ProxQP (dense, cold start, eps_abs as given, eps_rel = 0) on the same stage-wise QP written
// as a dense QP in (u_0 .. u_{H-1}, x_1 .. x_H) with the dynamics as equalities. Per QP: the
// largest |u_ours - u_proxqp|, the objective difference, and the natural KKT residual
// max |u - clamp(u - dJ/du, lb, ub)| of both solutions (plus ProxQP's bound violation).
//
//   subqp_agreement OUT.json [every=1] [eps_abs=1e-12] [max_iter=10000] [sets=rc] [horizons=15,30]
//     every: compare every k-th sub-QP; sets: r = reference, c = ceiling.
// Prints a summary line per (set, H) and writes the per-group statistics (and the 20 largest
// differences with both residuals) to OUT.json.
#include "dcmpc/controllers/nmpc/formulation.hpp"
#include "dcmpc/controllers/nmpc/nmpc_controller.hpp"
#include "dcmpc/solvers/proxqp_backend.hpp"
#include "replay_sets.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

using namespace dcmpc;
using namespace dcmpc::nmpc;

namespace {

constexpr int NU = kReducedStageSize, NX = 2;
using VecU = Eigen::Matrix<double, NU, 1>;

double objective(const NmpcStageQp& qp, const std::vector<VecU>& u) {
  Eigen::Vector2d x = qp.x0;
  double J = 0.0;
  for (int i = 0; i < qp.horizon; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    const VecU& ui = u[static_cast<size_t>(i)];
    J += 0.5 * x.dot(st.Q * x) + ui.dot(st.S * x) + 0.5 * ui.dot(st.R * ui) + st.q.dot(x) + st.r.dot(ui);
    x = st.A * x + st.B * ui + st.c;
  }
  return J + 0.5 * x.dot(qp.QN * x) + qp.qN.dot(x);
}

// natural residual max |u - clamp(u - g)| (g = dJ/du by the adjoint) and the bound violation
void residual(const NmpcStageQp& qp, const std::vector<VecU>& u, double& nat, double& viol) {
  const int H = qp.horizon;
  std::vector<Eigen::Vector2d> x(static_cast<size_t>(H + 1));
  x[0] = qp.x0;
  for (int i = 0; i < H; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    x[static_cast<size_t>(i + 1)] = st.A * x[static_cast<size_t>(i)] + st.B * u[static_cast<size_t>(i)] + st.c;
  }
  Eigen::Vector2d lam = qp.QN * x[static_cast<size_t>(H)] + qp.qN;
  nat = viol = 0.0;
  for (int i = H - 1; i >= 0; --i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    const VecU& ui = u[static_cast<size_t>(i)];
    const VecU g = st.R * ui + st.S * x[static_cast<size_t>(i)] + st.r + st.B.transpose() * lam;
    for (int j = 0; j < NU; ++j) {
      nat = std::max(nat, std::abs(ui[j] - std::min(std::max(ui[j] - g[j], st.lb[j]), st.ub[j])));
      viol = std::max({viol, st.lb[j] - ui[j], ui[j] - st.ub[j]});
    }
    lam = st.Q * x[static_cast<size_t>(i)] + st.S.transpose() * ui + st.q + st.A.transpose() * lam;
  }
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q / 100.0 * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1.0 - f) + v[i + 1] * f : v[i];
}

struct Record {
  double du, dobj, dobj_rel, res_ours, res_prox, viol_prox;
  int problem, index, prox_iter;
};

struct Group {
  std::string set;
  int H = 0;
  int problems = 0, observed = 0, compared = 0, prox_unsolved = 0, ours_unsolved = 0;
  double prox_seconds = 0.0;
  std::vector<Record> rec;
};

double max_of(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }

// The per-record columns of one group and its count beyond 1e-8 (printed and written to the JSON).
struct GroupStats {
  std::vector<double> du, dobj, dobj_rel, ro, rp, vp;
  int beyond = 0, beyond_ours_smaller = 0;
  explicit GroupStats(const Group& g) {
    for (const Record& r : g.rec) {
      du.push_back(r.du);
      dobj.push_back(r.dobj);
      dobj_rel.push_back(r.dobj_rel);
      ro.push_back(r.res_ours);
      rp.push_back(r.res_prox);
      vp.push_back(r.viol_prox);
      if (r.du > 1e-8) {
        ++beyond;
        beyond_ours_smaller += r.res_ours <= r.res_prox;
      }
    }
  }
};

struct Context {
  int every = 1, H = 15;
  size_t call = 0;
  int index = 0;
  long long seen = 0;
  double eps = 1e-12;
  int max_iter = 10000;
  Group* g = nullptr;
  std::unique_ptr<DenseQp> dense;
  std::unique_ptr<QpSolution> sol;
  std::unique_ptr<ProxQpBackend> prox;
};

void observe(void* ctx_, const SubQpReport& r) {
  Context& c = *static_cast<Context*>(ctx_);
  const int index = c.index++;
  if (!r.qp) return;
  ++c.g->observed;
  if (c.seen++ % c.every != 0) return;
  if (r.status != 0) {  // the controller's QP was not solved to optimality (budget, deadline)
    ++c.g->ours_unsolved;
    return;
  }
  const NmpcStageQp& qp = *static_cast<const NmpcStageQp*>(r.qp);
  const int H = qp.horizon, nu = NU * H, n = nu + NX * H;
  DenseQp& d = *c.dense;
  d.H.setZero();
  d.g.setZero();
  d.A.setZero();
  d.b.setZero();
  auto ui = [&](int i) { return NU * i; };
  auto xi = [&](int i) { return nu + NX * (i - 1); };  // x_1 .. x_H
  for (int i = 0; i < H; ++i) {
    const auto& st = qp.stage[static_cast<size_t>(i)];
    d.H.block<NU, NU>(ui(i), ui(i)) += st.R;
    d.g.segment<NU>(ui(i)) += st.r;
    if (i == 0) {
      d.g.segment<NU>(ui(0)) += st.S * qp.x0;
    } else {
      d.H.block<NX, NX>(xi(i), xi(i)) += st.Q;
      d.H.block<NU, NX>(ui(i), xi(i)) += st.S;
      d.H.block<NX, NU>(xi(i), ui(i)) += st.S.transpose();
      d.g.segment<NX>(xi(i)) += st.q;
    }
    // x_{i+1} - A x_i - B u_i = c (+ A x0 for i = 0)
    d.A.block<NX, NX>(NX * i, xi(i + 1)).setIdentity();
    d.A.block<NX, NU>(NX * i, ui(i)) = -st.B;
    if (i > 0) d.A.block<NX, NX>(NX * i, xi(i)) = -st.A;
    d.b.segment<NX>(NX * i) = st.c + (i == 0 ? Eigen::Vector2d(st.A * qp.x0) : Eigen::Vector2d::Zero());
    d.lb.segment<NU>(ui(i)) = st.lb;
    d.ub.segment<NU>(ui(i)) = st.ub;
  }
  d.H.block<NX, NX>(xi(H), xi(H)) += qp.QN;
  d.g.segment<NX>(xi(H)) += qp.qN;
  d.lb.tail(NX * H).setConstant(-1e20);
  d.ub.tail(NX * H).setConstant(1e20);
  d.hessian_changed = true;
  QpSettings s;
  s.tolerance = c.eps;
  s.max_iterations = c.max_iter;
  s.warm_start = false;
  const auto t0 = std::chrono::steady_clock::now();
  const QpStatus ps = c.prox->solve(d, *c.sol, s);
  c.g->prox_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (ps != QpStatus::kSolved) {
    ++c.g->prox_unsolved;
    return;
  }
  std::vector<VecU> ours(static_cast<size_t>(H)), theirs(static_cast<size_t>(H));
  double du = 0.0;
  for (int i = 0; i < H; ++i) {
    ours[static_cast<size_t>(i)] = r.z->segment<NU>(NU * i);
    theirs[static_cast<size_t>(i)] = c.sol->x.segment<NU>(ui(i));
    du = std::max(du, (ours[static_cast<size_t>(i)] - theirs[static_cast<size_t>(i)]).cwiseAbs().maxCoeff());
  }
  (void)n;
  Record rec{};
  rec.du = du;
  const double Jo = objective(qp, ours), Jp = objective(qp, theirs);
  rec.dobj = std::abs(Jo - Jp);
  rec.dobj_rel = rec.dobj / (1.0 + std::abs(Jp));
  double viol_ours = 0.0;
  residual(qp, ours, rec.res_ours, viol_ours);
  residual(qp, theirs, rec.res_prox, rec.viol_prox);
  rec.problem = static_cast<int>(c.call);
  rec.index = index;
  rec.prox_iter = c.sol->iterations;
  c.g->rec.push_back(rec);
  ++c.g->compared;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: subqp_agreement OUT.json [every=1] [eps_abs=1e-12] [max_iter=10000] [sets=rc] [horizons=15,30]\n");
    return 2;
  }
  const char* out = argv[1];
  const int every = argc > 2 ? std::max(1, std::atoi(argv[2])) : 1;
  const double eps = argc > 3 ? std::atof(argv[3]) : 1e-12;
  const int max_iter = argc > 4 ? std::atoi(argv[4]) : 10000;
  const std::string sets = argc > 5 ? argv[5] : "rc";
  std::vector<int> horizons;
  {
    std::string hs = argc > 6 ? argv[6] : "15,30";
    size_t pos = 0;
    while (pos < hs.size()) {
      const size_t e = hs.find(',', pos);
      horizons.push_back(std::atoi(hs.substr(pos, e == std::string::npos ? std::string::npos : e - pos).c_str()));
      if (e == std::string::npos) break;
      pos = e + 1;
    }
  }
  std::vector<Group> groups;
  for (char sc : sets) {
    const bool ceiling = sc == 'c';
    for (int H : horizons) {
      dcmpc_bench::RecordedSet set = dcmpc_bench::record_set(H, ceiling);
      Group g;
      g.set = ceiling ? "ceiling" : "reference";
      g.H = H;
      g.problems = static_cast<int>(set.problems.size());
      Context c;
      c.every = every;
      c.H = H;
      c.eps = eps;
      c.max_iter = max_iter;
      c.g = &g;
      const int nu = NU * H, n = nu + NX * H;
      c.dense = std::make_unique<DenseQp>(n, NX * H, 0);
      c.sol = std::make_unique<QpSolution>(n, NX * H, 0);
      c.prox = std::make_unique<ProxQpBackend>(n, NX * H, 0);
      NmpcParameters p;
      p.horizon = H;
      p.omega = RobotParameters{}.omega();
      NmpcController ctl(p);
      ctl.set_sub_qp_observer(&observe, &c);
      for (size_t k = 0; k < set.problems.size(); ++k) {
        c.call = k;
        c.index = 0;
        ControllerOutput o;
        ctl.compute(set.problems[k].input, o);
      }
      const GroupStats st(g);
      std::printf("[agreement] %s H = %d: %d problems, %d sub-QPs observed, %d compared (ProxQP unsolved %d, ours not "
                  "solved %d), ProxQP %.1f s: |u - u_proxqp| max %.3g p99 %.3g median %.3g; |J - J_proxqp| max %.3g p99 %.3g "
                  "(relative max %.3g); KKT residual ours max %.3g p99 %.3g, ProxQP max %.3g p99 %.3g; beyond 1e-8: %d (ours "
                  "the smaller residual on %d)\n",
                  g.set.c_str(), H, g.problems, g.observed, g.compared, g.prox_unsolved, g.ours_unsolved, g.prox_seconds,
                  max_of(st.du), percentile(st.du, 99), percentile(st.du, 50), max_of(st.dobj), percentile(st.dobj, 99),
                  max_of(st.dobj_rel), max_of(st.ro), percentile(st.ro, 99), max_of(st.rp), percentile(st.rp, 99),
                  st.beyond, st.beyond_ours_smaller);
      std::fflush(stdout);
      groups.push_back(std::move(g));
    }
  }
  FILE* f = std::fopen(out, "w");
  if (!f) return 1;
  std::fprintf(f, "{\"every\": %d, \"eps_abs\": %.3g, \"max_iter\": %d, \"groups\": [", every, eps, max_iter);
  long long total = 0;
  std::vector<double> all_du, all_dobj;
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const Group& g = groups[gi];
    const GroupStats st(g);
    all_du.insert(all_du.end(), st.du.begin(), st.du.end());
    all_dobj.insert(all_dobj.end(), st.dobj.begin(), st.dobj.end());
    total += g.compared;
    std::fprintf(f, "%s{\"set\": \"%s\", \"horizon\": %d, \"problems\": %d, \"subqps_observed\": %d, \"compared\": %d, "
                 "\"proxqp_unsolved\": %d, \"ours_not_solved\": %d, \"proxqp_seconds\": %.2f, "
                 "\"du_max\": %.3e, \"du_p99\": %.3e, \"du_median\": %.3e, \"dobj_max\": %.3e, \"dobj_p99\": %.3e, "
                 "\"dobj_rel_max\": %.3e, \"residual_ours_max\": %.3e, \"residual_ours_p99\": %.3e, "
                 "\"residual_proxqp_max\": %.3e, \"residual_proxqp_p99\": %.3e, \"proxqp_bound_violation_max\": %.3e, "
                 "\"beyond_1e8\": %d, \"beyond_1e8_ours_smaller_residual\": %d, \"largest\": [",
                 gi ? ", " : "", g.set.c_str(), g.H, g.problems, g.observed, g.compared, g.prox_unsolved, g.ours_unsolved,
                 g.prox_seconds, max_of(st.du), percentile(st.du, 99), percentile(st.du, 50), max_of(st.dobj),
                 percentile(st.dobj, 99), max_of(st.dobj_rel), max_of(st.ro), percentile(st.ro, 99), max_of(st.rp),
                 percentile(st.rp, 99), max_of(st.vp), st.beyond, st.beyond_ours_smaller);
    std::vector<Record> top = g.rec;
    std::sort(top.begin(), top.end(), [](const Record& a, const Record& b) { return a.du > b.du; });
    for (size_t q = 0; q < std::min<size_t>(20, top.size()); ++q)
      std::fprintf(f, "%s{\"problem\": %d, \"index\": %d, \"du\": %.3e, \"dobj\": %.3e, \"residual_ours\": %.3e, "
                   "\"residual_proxqp\": %.3e, \"proxqp_violation\": %.3e, \"proxqp_iterations\": %d}",
                   q ? ", " : "", top[q].problem, top[q].index, top[q].du, top[q].dobj, top[q].res_ours, top[q].res_prox,
                   top[q].viol_prox, top[q].prox_iter);
    std::fprintf(f, "]}");
  }
  std::fprintf(f, "], \"compared\": %lld, \"du_max\": %.3e, \"du_p99\": %.3e, \"dobj_max\": %.3e, \"dobj_p99\": %.3e}\n", total,
               max_of(all_du), percentile(all_du, 99), max_of(all_dobj), percentile(all_dobj, 99));
  std::fclose(f);
  std::printf("[agreement] total: %lld sub-QPs compared; |u - u_proxqp| max %.3g p99 %.3g; |J - J_proxqp| max %.3g p99 %.3g -> %s\n",
              total, max_of(all_du), percentile(all_du, 99), max_of(all_dobj), percentile(all_dobj, 99), out);
  return 0;
}
