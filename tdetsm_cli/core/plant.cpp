// The compiled plant: the event-located RK4 plant of eventplant.py and the Moreau fallback of
// plant.py, with Pinocchio as the dynamics engine (its ABA, CRBA and non-linear effects, from
// its headers, on a model rebuilt here joint by joint from the Python model: compiled.py
// hands over the joint types, placements, inertias, armature and gravity); then the loop of
// simulation.py around a controller (core.hpp's Loop, ClosedLoop) and the batch entry point.
// Each function says which Python function it mirrors; the algorithms are documented there.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include "controller.hpp"
#include "core.hpp"
#include "friction.hpp"

namespace tdetsm {

// The joints an arm may have: revolute and prismatic, axis-aligned or not.  A small joint
// collection keeps the compile short; pinocchio's models reference the mimic joint, so it is
// in the list (never used).
template <typename _Scalar, int _Options>
struct ArmJoints {
  typedef _Scalar Scalar;
  static constexpr int Options = _Options;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 0> JointModelRX;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 1> JointModelRY;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 2> JointModelRZ;
  typedef pinocchio::JointModelRevoluteUnalignedTpl<Scalar, Options> JointModelRevoluteUnaligned;
  typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 0> JointModelPX;
  typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 1> JointModelPY;
  typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 2> JointModelPZ;
  typedef pinocchio::JointModelPrismaticUnalignedTpl<Scalar, Options> JointModelPrismaticUnaligned;
  typedef boost::variant<
      JointModelRX, JointModelRY, JointModelRZ, JointModelRevoluteUnaligned, JointModelPX,
      JointModelPY, JointModelPZ, JointModelPrismaticUnaligned,
      boost::recursive_wrapper<pinocchio::JointModelMimicTpl<Scalar, Options, ArmJoints>>>
      JointModelVariant;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 0> JointDataRX;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 1> JointDataRY;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 2> JointDataRZ;
  typedef pinocchio::JointDataRevoluteUnalignedTpl<Scalar, Options> JointDataRevoluteUnaligned;
  typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 0> JointDataPX;
  typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 1> JointDataPY;
  typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 2> JointDataPZ;
  typedef pinocchio::JointDataPrismaticUnalignedTpl<Scalar, Options> JointDataPrismaticUnaligned;
  typedef boost::variant<
      JointDataRX, JointDataRY, JointDataRZ, JointDataRevoluteUnaligned, JointDataPX, JointDataPY,
      JointDataPZ, JointDataPrismaticUnaligned,
      boost::recursive_wrapper<pinocchio::JointDataMimicTpl<Scalar, Options, ArmJoints>>>
      JointDataVariant;
};

typedef pinocchio::ModelTpl<double, 0, ArmJoints> Model;
typedef pinocchio::DataTpl<double, 0, ArmJoints> Data;
typedef ArmJoints<double, 0> J;
typedef Eigen::Matrix<double, Eigen::Dynamic, 1, 0, MAXJ, 1> Vec;
typedef Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, MAXJ, MAXJ> Mat;

}  // namespace tdetsm

namespace tdetsm {

struct Disturbance {
  int n = 0;
  std::vector<int> kind;
  std::vector<Vec> a, b;
  std::vector<double> f, phi;

  // tau_d(t, q, v): the terms summed in order (disturbance.py)
  Vec torque(double t, const Vec& q) const {
    Vec total = Vec::Zero(n);
    for (size_t k = 0; k < kind.size(); ++k) {
      Vec term(n);
      if (kind[k] == 0)
        term = a[k].cwiseProduct(q - b[k]);
      else if (kind[k] == 1)
        term = a[k] * std::sin(2.0 * M_PI * f[k] * t + phi[k]);
      else
        term = a[k];
      total = k == 0 ? term : Vec(total + term);
    }
    return total;
  }
};

// The torque the arm feels over one piece of a period (actuator.py's Torque): u held, or,
// behind a torque loop of bandwidth w, u + (tau_0 - u) exp(-w (t - t_0)).
struct Torque {
  Vec u, tau0;
  double t0 = 0.0, w = 0.0;
  bool loop = false;  // a torque loop of bandwidth w is on
  Vec at(double tt) const { return loop ? Vec(u + (tau0 - u) * std::exp(-w * (tt - t0))) : u; }
};

struct Stage {
  Vec a, f, d;  // acceleration, dry friction (holding torque on stuck joints), tau_d
};

typedef std::array<bool, MAXJ> Mask;

inline bool any(const Mask& m, int n) {
  for (int i = 0; i < n; ++i)
    if (m[i]) return true;
  return false;
}

// eventplant.illinois: the fraction of a step at (just after) its first event, by Illinois
// false position on [0, 1].  eval(mid, trig, tm) gives the smallest normalized event function
// of the events in trig at that fraction and sets tm to the events triggered there; count of
// them in the masks.  Should another event show up first, the bracket moves to it.
template <class Events, class Eval>
double illinois(double glo, double ghi, Events trig, int count, Eval eval) {
  double lo = 0.0, hi = 1.0;
  int last = 0;
  for (int it = 0; it < LOCATE_ITER; ++it) {
    if (hi - lo <= 1e-10) break;
    double mid;
    if (glo > 0.0 && ghi < 0.0) {
      mid = hi - ghi * (hi - lo) / (ghi - glo);  // false position
      mid = std::min(std::max(mid, lo + 1e-12), hi - 1e-12);
    } else {
      mid = 0.5 * (lo + hi);
    }
    Events tm{};
    const double gm = eval(mid, trig, tm);
    bool other = false, some = false;
    for (int i = 0; i < count; ++i) {
      other = other || (tm[i] && !trig[i]);
      some = some || tm[i];
    }
    if (other) {  // another event comes first: bisect towards it
      hi = mid;
      ghi = -1.0;
      trig = tm;
      last = 0;
      continue;
    }
    if (some) {
      hi = mid;
      ghi = std::min(gm, -1e-300);
      if (last == -1) glo *= 0.5;  // Illinois
      last = -1;
    } else {
      lo = mid;
      glo = std::max(gm, 1e-300);
      if (last == 1) ghi *= 0.5;
      last = 1;
    }
  }
  return hi;
}

// One arm: the model and data, friction, disturbance; the state and modes of eventplant.py.
struct Arm {
  Model model;
  std::unique_ptr<Data> data;
  int n = 0;
  Friction fr;
  Disturbance dist;
  FrictionSolver decider;
  Mask dry{};
  double h = 0.0;
  // state
  double t = 0.0;
  Vec q, v, sigma;
  Mask stuck{};
  bool decided = false;
  long events = 0, fallbacks = 0;
  double time_events = 0.0;
  bool profile = false;
  // the drive train (drivetrain.py), when the spec has one: stiffness, half the gap, motor
  // inertia at the link, damping; its state (the motor's angle and speed at the link) and modes
  bool has_drive = false;
  Vec K, half, J, D;
  Mask gapped{};
  Vec th, w, msigma, contact;
  Mask mstuck{};

  // the model, friction and disturbance of a spec (compiled.py lays it out from the Python
  // model); throws std::invalid_argument where the spec makes no arm
  void build(const PlantSpec& r) {
    n = r.n;
    if (n < 1 || n > MAXJ)
      throw std::invalid_argument("the plant takes 1 to " + std::to_string(MAXJ) + " joints, got " +
                                  std::to_string(n));
    model = Model();
    for (int i = 0; i < n; ++i) {
      const double* P = r.placement.data() + 12 * i;
      Eigen::Matrix3d R;
      R << P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8];
      pinocchio::SE3 M(R, Eigen::Vector3d(P[9], P[10], P[11]));
      Eigen::Vector3d axis(r.axis[3 * i], r.axis[3 * i + 1], r.axis[3 * i + 2]);
      const int parent = r.parent[i];
      if (parent < 0 || parent > i)
        throw std::invalid_argument("parent: joint " + std::to_string(i + 1) + " has parent " +
                                    std::to_string(parent) + ", not an earlier joint or 0");
      const std::string name = "j" + std::to_string(i + 1);
      pinocchio::JointIndex id;
      switch (r.joint_type[i]) {
        case 0:
          id = model.addJoint(parent, J::JointModelRX(), M, name);
          break;
        case 1:
          id = model.addJoint(parent, J::JointModelRY(), M, name);
          break;
        case 2:
          id = model.addJoint(parent, J::JointModelRZ(), M, name);
          break;
        case 3:
          id = model.addJoint(parent, J::JointModelRevoluteUnaligned(axis), M, name);
          break;
        case 4:
          id = model.addJoint(parent, J::JointModelPX(), M, name);
          break;
        case 5:
          id = model.addJoint(parent, J::JointModelPY(), M, name);
          break;
        case 6:
          id = model.addJoint(parent, J::JointModelPZ(), M, name);
          break;
        case 7:
          id = model.addJoint(parent, J::JointModelPrismaticUnaligned(axis), M, name);
          break;
        default:
          throw std::invalid_argument("joint_type: code " + std::to_string(r.joint_type[i]) +
                                      " of joint " + std::to_string(i + 1) + " is not 0 to " +
                                      std::to_string(N_JOINT_TYPES - 1));
      }
      const double* I = r.inertia.data() + 13 * i;
      Eigen::Matrix3d Ic;
      Ic << I[4], I[5], I[6], I[7], I[8], I[9], I[10], I[11], I[12];
      model.inertias[id] = pinocchio::Inertia(I[0], Eigen::Vector3d(I[1], I[2], I[3]), Ic);
    }
    for (int i = 0; i < n; ++i) model.armature[i] = r.armature[i];
    model.gravity.linear(Eigen::Vector3d(r.gravity[0], r.gravity[1], r.gravity[2]));
    data.reset(new Data(model));
    fr.set(n, r.B.data(), r.Fc.data(), r.Fs.data(), r.vs.data());
    for (int i = 0; i < n; ++i) dry[i] = r.Fs[i] > 0.0;
    decider = FrictionSolver(fr, DECIDE_STEP);
    dist = Disturbance();
    dist.n = n;
    for (size_t k = 0; k < r.term_kind.size(); ++k) {
      if (r.term_kind[k] < 0 || r.term_kind[k] >= N_TERM_KINDS)
        throw std::invalid_argument("term_kind: code " + std::to_string(r.term_kind[k]) +
                                    " is not 0 to " + std::to_string(N_TERM_KINDS - 1));
      dist.kind.push_back(r.term_kind[k]);
      dist.a.push_back(Eigen::Map<const Eigen::VectorXd>(r.term_a.data() + k * n, n));
      dist.b.push_back(Eigen::Map<const Eigen::VectorXd>(r.term_b.data() + k * n, n));
      dist.f.push_back(r.term_f[k]);
      dist.phi.push_back(r.term_phi[k]);
    }
    if (!(r.h > 0.0) || r.substeps < 1)
      throw std::invalid_argument("h must be > 0 and substeps >= 1");
    h = r.h;
    has_drive = !r.drive_stiffness.empty();
    if (has_drive) {
      K = Vec(n), half = Vec(n), J = Vec(n), D = Vec(n);
      for (int i = 0; i < n; ++i) {
        K[i] = r.drive_stiffness[i];
        half[i] = 0.5 * r.drive_backlash[i];
        J[i] = r.drive_inertia[i];
        D[i] = r.drive_damping[i];
        gapped[i] = half[i] > 0.0;
        if (!(K[i] > 0.0 && J[i] > 0.0 && half[i] >= 0.0 && D[i] >= 0.0))
          throw std::invalid_argument("drive: joint " + std::to_string(i + 1) +
                                      ": stiffness and inertia > 0, backlash and damping >= 0");
      }
    }
  }

  void reset(const Vec& q0, const Vec& v0, double t0) {
    q = q0;
    v = v0;
    t = t0;
    sigma = Vec(n);
    for (int i = 0; i < n; ++i) {
      stuck[i] = v[i] == 0.0;
      sigma[i] = sgn(v[i]);
    }
    decided = false;
    if (has_drive) {  // the motor with the link, the transmission relaxed (DrivePlant.reset)
      th = q0;
      w = v0;
      msigma = Vec(n);
      contact = Vec::Zero(n);
      for (int i = 0; i < n; ++i) {
        mstuck[i] = w[i] == 0.0;
        msigma[i] = sgn(w[i]);
      }
    }
  }

  Mat mass_matrix(const Vec& qq) {  // M(q), mirrored from the upper triangle crba fills
    pinocchio::crba(model, *data, qq);
    Mat M = data->M;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < i; ++j) M(i, j) = M(j, i);
    return M;
  }

  Vec nle(const Vec& qq, const Vec& vv) {
    return pinocchio::nonLinearEffects(model, *data, qq, vv);
  }

  // EventPlant._accel
  void accel(double tt, const Vec& qq, const Vec& vv, const Torque& dr, const Mask& st,
             const Vec& sg, Stage& out) {
    const Vec tau = dr.at(tt);
    out.d = dist.torque(tt, qq);
    Vec f_dry(n);
    const bool any_stuck = any(st, n);
    for (int i = 0; i < n; ++i) f_dry[i] = st[i] ? 0.0 : fr.level(i, vv[i]) * sg[i];
    Vec u(n);
    for (int i = 0; i < n; ++i) u[i] = tau[i] - out.d[i] - fr.B[i] * vv[i] - f_dry[i];
    if (!any_stuck) {
      out.a = pinocchio::aba(model, *data, qq, vv, u);
      out.f = f_dry;
      return;
    }
    Mat M = mass_matrix(qq);
    Vec rhs = u - nle(qq, vv);
    out.a = Vec::Zero(n);
    int F[MAXJ], m = 0;
    for (int i = 0; i < n; ++i)
      if (!st[i]) F[m++] = i;
    if (m > 0) {
      Mat A(m, m);
      Vec b(m);
      for (int x = 0; x < m; ++x) {
        b[x] = rhs[F[x]];
        for (int y = 0; y < m; ++y) A(x, y) = M(F[x], F[y]);
      }
      Vec sol = A.llt().solve(b);
      for (int x = 0; x < m; ++x) out.a[F[x]] = sol[x];
    }
    Vec lam = rhs - M * out.a;
    out.f = Vec(n);
    for (int i = 0; i < n; ++i) out.f[i] = st[i] ? lam[i] : f_dry[i];
  }

  // rk4_step in fixed modes, the stuck joints' velocities kept at zero (EventPlant._rk4)
  void rk4(double tt, const Vec& qq, const Vec& vv, const Torque& tau, const Mask& st,
           const Vec& sg, double H, const Stage& k1, Vec& q_new, Vec& v_new, Vec& f_int,
           Vec& d_int) {
    Stage k2, k3, k4;
    Vec q2 = qq + 0.5 * H * vv, v2 = vv + 0.5 * H * k1.a;
    accel(tt + 0.5 * H, q2, v2, tau, st, sg, k2);
    Vec q3 = qq + 0.5 * H * v2, v3 = vv + 0.5 * H * k2.a;
    accel(tt + 0.5 * H, q3, v3, tau, st, sg, k3);
    Vec q4 = qq + H * v3, v4 = vv + H * k3.a;
    accel(tt + H, q4, v4, tau, st, sg, k4);
    const double w = H / 6.0;
    q_new = qq + w * (vv + 2.0 * v2 + 2.0 * v3 + v4);
    v_new = vv + w * (k1.a + 2.0 * k2.a + 2.0 * k3.a + k4.a);
    f_int = w * (k1.f + 2.0 * k2.f + 2.0 * k3.f + k4.f);
    d_int = w * (k1.d + 2.0 * k2.d + 2.0 * k3.d + k4.d);
    for (int i = 0; i < n; ++i)
      if (st[i]) v_new[i] = 0.0;
  }

  // EventPlant._event_values
  Vec event_values(const Vec& vv, const Mask& st, const Vec& sg, const Stage* k) const {
    Vec g(n);
    const bool use = k && any(st, n);
    for (int i = 0; i < n; ++i)
      g[i] = (use && st[i]) ? fr.Fs[i] - std::fabs(k->f[i]) : vv[i] * sg[i];
    return g;
  }

  // EventPlant._triggered
  Mask triggered(const Vec& vv, const Mask& st, const Vec& sg, const Stage* k) const {
    Mask out{};
    const bool any_stuck = any(st, n);
    for (int i = 0; i < n; ++i) {
      const bool slid_through = !st[i] && dry[i] && vv[i] * sg[i] < 0.0;
      const bool breaks =
          any_stuck && st[i] && std::fabs(k->f[i]) > fr.Fs[i] * (1.0 + 1e-12) + 1e-300;
      out[i] = slid_through || breaks;
    }
    return out;
  }

  // EventPlant._locate: fraction of the step at (just after) the first event
  double locate(double tt, const Vec& qq, const Vec& vv, const Torque& tau, const Mask& st,
                const Vec& sg, double H, const Stage& k1, const Vec& v_end, const Stage& k_end,
                Mask trig) {
    Vec g0 = event_values(vv, st, sg, &k1);
    Vec g1 = event_values(v_end, st, sg, &k_end);
    Vec scale(n);
    for (int i = 0; i < n; ++i) {
      scale[i] = trig[i] ? std::fabs(g0[i]) + std::fabs(g1[i]) : 1.0;
      if (scale[i] == 0.0) scale[i] = 1.0;
    }
    auto gmin = [&](const Vec& g, const Mask& tr) {
      double m = INFINITY;
      for (int i = 0; i < n; ++i)
        if (tr[i]) m = std::min(m, g[i] / scale[i]);
      return m;
    };
    Vec qm, vm, fi, di;
    Stage km;
    auto eval = [&](double mid, const Mask& tr, Mask& tm) {
      rk4(tt, qq, vv, tau, st, sg, mid * H, k1, qm, vm, fi, di);
      accel(tt + mid * H, qm, vm, tau, st, sg, km);
      tm = triggered(vm, st, sg, &km);
      return gmin(event_values(vm, st, sg, &km), tr);
    };
    return illinois(gmin(g0, trig), gmin(g1, trig), trig, n, eval);
  }

  // EventPlant._decide: new (stuck, sigma) at an event state
  bool decide(double tt, const Vec& qq, const Vec& vv, const Torque& tau, Mask& st, Vec& sg,
              const Mask& forced) {
    Vec tau_d = dist.torque(tt, qq);
    Vec a_free = pinocchio::aba(model, *data, qq, vv, tau.at(tt) - tau_d);
    pinocchio::crba(model, *data, qq);
    Mat M = data->M;  // upper triangle read
    double vb[MAXJ], vf[MAXJ], vn[MAXJ], pd[MAXJ], pv[MAXJ];
    bool at_rest[MAXJ];
    for (int i = 0; i < n; ++i) {
      vb[i] = vv[i];
      vf[i] = vv[i] + DECIDE_STEP * a_free[i];
      at_rest[i] = vv[i] == 0.0;
    }
    if (!decider.solve(vb, vf, M.data(), at_rest, vn, pd, pv)) return false;
    Mask new_stuck{};
    Vec new_sigma(n);
    Mask keep{};
    for (int i = 0; i < n; ++i) {
      new_stuck[i] = at_rest[i] && vn[i] == 0.0;
      new_sigma[i] = at_rest[i] ? sgn(vn[i]) : sgn(vv[i]);
      keep[i] = forced[i] && st[i] && new_stuck[i];
    }
    if (any(keep, n)) {  // a tie at F_s to round-off: slip the way the holding torque pushes
      Stage k;
      accel(tt, qq, vv, tau, st, sg, k);
      for (int i = 0; i < n; ++i)
        if (keep[i]) {
          new_stuck[i] = false;
          new_sigma[i] = -sgn(k.f[i]);
        }
    }
    st = new_stuck;
    sg = new_sigma;
    return true;
  }

  // EventPlant._fallback: the rest of a period with the Moreau scheme of plant.py
  bool fallback(double tt, double t_end, Vec& qq, Vec& vv, const Torque& tau, Mask& st, Vec& d_rest,
                Vec& f_rest) {
    ++fallbacks;
    const int steps = FALLBACK_STEPS;
    const double hs = (t_end - tt) / steps;
    FrictionSolver solver(fr, hs);
    Vec dry_sum = Vec::Zero(n), dist_sum = Vec::Zero(n);
    bool stk[MAXJ];
    for (int i = 0; i < n; ++i) stk[i] = vv[i] == 0.0;
    for (int k = 0; k < steps; ++k) {
      Vec tau_d = dist.torque(tt + k * hs, qq);
      Vec a = pinocchio::aba(model, *data, qq, vv, tau.at(tt + k * hs) - tau_d);
      pinocchio::crba(model, *data, qq);
      Mat M = data->M;
      double vb[MAXJ], vf[MAXJ], vn[MAXJ], pd[MAXJ], pv[MAXJ];
      for (int i = 0; i < n; ++i) {
        vb[i] = vv[i];
        vf[i] = vv[i] + hs * a[i];
      }
      if (!solver.solve(vb, vf, M.data(), stk, vn, pd, pv)) return false;
      for (int i = 0; i < n; ++i) {
        vv[i] = vn[i];
        stk[i] = vn[i] == 0.0;
        qq[i] = qq[i] + hs * vv[i];
        dry_sum[i] -= pd[i];
      }
      dist_sum += tau_d;
    }
    const double T = t_end - tt;
    for (int i = 0; i < n; ++i) st[i] = stk[i];
    d_rest = (dist_sum / steps) * T;
    f_rest = (dry_sum / T) * T;
    return true;
  }

  // ---- the drive train: DrivePlant of drivetrain.py, function for function ----
  struct DState {
    Vec q, v, th, w;
  };
  struct DStage {
    Vec qdd, thdd, f, d;
  };

  // drive.Drive.torque: K dz(x) + D x_dot in contact, exactly 0 inside the gap
  Vec spring(const Vec& x, const Vec& rate, const Vec& c) const {
    Vec out(n);
    for (int i = 0; i < n; ++i) {
      const double s = K[i] * (x[i] - c[i] * half[i]) + D[i] * rate[i];
      out[i] = (gapped[i] && c[i] == 0.0) ? 0.0 : s;
    }
    return out;
  }

  // DrivePlant._engaged: the force the teeth on `side` would press with (positive: pressing)
  double engaged(int i, double x, double rate, double side) const {
    return K[i] * (side * x - half[i]) + D[i] * side * rate;
  }

  // DrivePlant._contact
  Vec contact_of(const Vec& x, const Vec& rate) const {
    Vec c(n);
    for (int i = 0; i < n; ++i) {
      const double side = sgn(x[i]);
      const bool press = std::fabs(x[i]) >= half[i] && engaged(i, x[i], rate[i], side) > 0.0;
      c[i] = (gapped[i] && press) ? side : 0.0;
    }
    return c;
  }

  // DrivePlant._accel
  void daccel(double tt, const DState& s, const Torque& dr, const Mask& st, const Vec& sg,
              const Vec& c, DStage& out) {
    const Vec tau = dr.at(tt);
    const Vec ts = spring(s.th - s.q, s.w - s.v, c);
    out.d = dist.torque(tt, s.q);
    out.qdd = pinocchio::aba(model, *data, s.q, s.v, ts - out.d);
    out.f = Vec(n);
    out.thdd = Vec(n);
    for (int i = 0; i < n; ++i) {
      const double u = tau[i] - ts[i] - fr.B[i] * s.w[i];
      out.f[i] = st[i] ? u : fr.level(i, s.w[i]) * sg[i];
      out.thdd[i] = st[i] ? 0.0 : (u - out.f[i]) / J[i];
    }
  }

  // DrivePlant._rk4
  void drk4(double tt, const DState& s, const Torque& dr, const Mask& st, const Vec& sg,
            const Vec& c, double H, const DStage& k1, DState& o, Vec& f_int, Vec& d_int) {
    auto moved = [&](const DState& stage, const DStage& k, double a) {
      return DState{s.q + a * stage.v, s.v + a * k.qdd, s.th + a * stage.w, s.w + a * k.thdd};
    };
    DStage k2, k3, k4;
    const DState s2 = moved(s, k1, 0.5 * H);
    daccel(tt + 0.5 * H, s2, dr, st, sg, c, k2);
    const DState s3 = moved(s2, k2, 0.5 * H);
    daccel(tt + 0.5 * H, s3, dr, st, sg, c, k3);
    const DState s4 = moved(s3, k3, H);
    daccel(tt + H, s4, dr, st, sg, c, k4);
    const double a = H / 6.0;
    o.q = s.q + a * (s.v + 2.0 * s2.v + 2.0 * s3.v + s4.v);
    o.v = s.v + a * (k1.qdd + 2.0 * k2.qdd + 2.0 * k3.qdd + k4.qdd);
    o.th = s.th + a * (s.w + 2.0 * s2.w + 2.0 * s3.w + s4.w);
    o.w = s.w + a * (k1.thdd + 2.0 * k2.thdd + 2.0 * k3.thdd + k4.thdd);
    for (int i = 0; i < n; ++i)
      if (st[i]) o.w[i] = 0.0;
    f_int = a * (k1.f + 2.0 * k2.f + 2.0 * k3.f + k4.f);
    d_int = a * (k1.d + 2.0 * k2.d + 2.0 * k3.d + k4.d);
  }

  // DrivePlant._event_values, (motor, gap) as one vector of 2n
  std::array<double, 2 * MAXJ> devents(const DState& s, const Mask& st, const Vec& sg, const Vec& c,
                                       const DStage& k) const {
    std::array<double, 2 * MAXJ> g{};
    for (int i = 0; i < n; ++i) {
      const double motor = st[i] ? fr.Fs[i] - std::fabs(k.f[i]) : s.w[i] * sg[i];
      g[i] = (dry[i] || st[i]) ? motor : 1.0;
      const double x = s.th[i] - s.q[i], rate = s.w[i] - s.v[i];
      const double side = c[i] == 0.0 ? sgn(x) : c[i];
      const double force = engaged(i, x, rate, side);
      const double inside = std::fabs(x) <= half[i] ? half[i] - std::fabs(x) : -force;
      g[n + i] = gapped[i] ? (c[i] == 0.0 ? inside : force) : 1.0;
    }
    return g;
  }

  typedef std::array<bool, 2 * MAXJ> Events;

  // DrivePlant._triggered
  Events dtriggered(const DState& s, const Mask& st, const Vec& sg, const Vec& c,
                    const DStage& k) const {
    const auto g = devents(s, st, sg, c, k);
    Events out{};
    for (int i = 0; i < n; ++i) {
      const bool breaks = st[i] && std::fabs(k.f[i]) > fr.Fs[i] * (1.0 + 1e-12) + 1e-300;
      out[i] = st[i] ? breaks : g[i] < 0.0;
      out[n + i] = g[n + i] < 0.0;
    }
    return out;
  }

  bool any_event(const Events& e) const {
    for (int i = 0; i < 2 * n; ++i)
      if (e[i]) return true;
    return false;
  }

  // DrivePlant._locate
  double dlocate(double tt, const DState& s, const Torque& dr, const Mask& st, const Vec& sg,
                 const Vec& c, double H, const DStage& k1, const DState& s_end, const DStage& k_end,
                 Events trig) {
    const auto g0 = devents(s, st, sg, c, k1);
    const auto g1 = devents(s_end, st, sg, c, k_end);
    double scale[2 * MAXJ];
    for (int i = 0; i < 2 * n; ++i) {
      scale[i] = trig[i] ? std::fabs(g0[i]) + std::fabs(g1[i]) : 1.0;
      if (scale[i] == 0.0) scale[i] = 1.0;
    }
    auto gmin = [&](const std::array<double, 2 * MAXJ>& g, const Events& tr) {
      double m = INFINITY;
      for (int i = 0; i < 2 * n; ++i)
        if (tr[i]) m = std::min(m, g[i] / scale[i]);
      return m;
    };
    DState sm;
    DStage km;
    Vec fi, di;
    auto eval = [&](double mid, const Events& tr, Events& tm) {
      drk4(tt, s, dr, st, sg, c, mid * H, k1, sm, fi, di);
      daccel(tt + mid * H, sm, dr, st, sg, c, km);
      tm = dtriggered(sm, st, sg, c, km);
      return gmin(devents(sm, st, sg, c, km), tr);
    };
    return illinois(gmin(g0, trig), gmin(g1, trig), trig, 2 * n, eval);
  }

  // DrivePlant._decide
  void ddecide(double tt, DState& s, const Torque& dr, Mask& st, Vec& sg, Vec& c,
               const Events& trig) {
    for (int i = 0; i < n; ++i)
      if (trig[i] && !st[i]) s.w[i] = 0.0;              // a sliding motor reaching rest
    const Vec now = contact_of(s.th - s.q, s.w - s.v);  // then the gaps, at that speed
    for (int i = 0; i < n; ++i)
      if (trig[n + i]) c[i] = now[i];
    const Vec tau = dr.at(tt);
    const Vec push = tau - spring(s.th - s.q, s.w - s.v, c);
    for (int i = 0; i < n; ++i) {
      const bool at_rest = s.w[i] == 0.0;
      const bool hold = at_rest && dry[i] && std::fabs(push[i]) <= fr.Fs[i];
      st[i] = (trig[i] ? hold : st[i]) && at_rest;
      sg[i] = at_rest ? (st[i] ? 0.0 : sgn(push[i])) : sgn(s.w[i]);
    }
  }

  // DrivePlant.advance
  bool advance_drive(const Torque& tau, int steps, double h, Vec& dry_mean) {
    const double T = steps * h;
    const double t0 = t;
    DState s{q, v, th, w};
    Mask st = mstuck;
    Vec sg = msigma, c = contact;
    Vec dry_sum = Vec::Zero(n), dist_sum = Vec::Zero(n);
    if (!decided) {  // the motors at rest and every gap, at the first period
      Events start{};
      for (int i = 0; i < n; ++i) start[i] = s.w[i] == 0.0, start[n + i] = true;
      ddecide(t0, s, tau, st, sg, c, start);
      decided = true;
    }
    DStage k1, k_end, ke;
    daccel(t0, s, tau, st, sg, c, k1);
    Events trig = dtriggered(s, st, sg, c, k1);
    if (any_event(trig)) {
      ddecide(t0, s, tau, st, sg, c, trig);
      daccel(t0, s, tau, st, sg, c, k1);
    }
    double tt = t0;
    int ev = 0, k = 0;
    DState s1;
    Vec f_int, d_int;
    while (k < steps) {
      const double target = t0 + (k + 1) * h;
      const double H = target - tt;
      drk4(tt, s, tau, st, sg, c, H, k1, s1, f_int, d_int);
      daccel(target, s1, tau, st, sg, c, k_end);
      trig = dtriggered(s1, st, sg, c, k_end);
      if (!any_event(trig) || ev >= MAX_EVENTS) {
        if (any_event(trig)) {  // an event storm: the modes change at the step's end
          ++fallbacks;
          ddecide(target, s1, tau, st, sg, c, trig);
          daccel(target, s1, tau, st, sg, c, k_end);
        }
        s = s1;
        tt = target;
        k1 = k_end;
        dry_sum += f_int;
        dist_sum += d_int;
        ++k;
        continue;
      }
      auto c0 = std::chrono::steady_clock::now();
      const double hi = dlocate(tt, s, tau, st, sg, c, H, k1, s1, k_end, trig);
      const double He = hi * H;
      DState se;
      drk4(tt, s, tau, st, sg, c, He, k1, se, f_int, d_int);
      s = se;
      tt = tt + He;
      dry_sum += f_int;
      dist_sum += d_int;
      daccel(tt, s, tau, st, sg, c, ke);
      const Events now = dtriggered(s, st, sg, c, ke);
      ddecide(tt, s, tau, st, sg, c, any_event(now) ? now : trig);
      daccel(tt, s, tau, st, sg, c, k1);
      ++ev;
      ++events;
      if (profile)
        time_events += std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
    }
    q = s.q, v = s.v, th = s.th, w = s.w;
    mstuck = st, msigma = sg, contact = c;
    for (int i = 0; i < n; ++i) stuck[i] = st[i];
    t = t0 + T;
    dry_mean = dry_sum / T;
    return true;
  }

  // EventPlant.advance: hold tau over `steps` RK4 steps of h; their mean dry friction
  bool advance(const Torque& tau, int steps, double h, Vec& dry_mean) {
    if (has_drive) return advance_drive(tau, steps, h, dry_mean);
    const double T = steps * h;
    const double t0 = t;
    const double t_end = t0 + T;
    Vec dry_sum = Vec::Zero(n), dist_sum = Vec::Zero(n);
    const Mask none{};
    if (!decided) {
      if (!decide(t0, q, v, tau, stuck, sigma, none)) return false;
      decided = true;
    }
    Stage k1, k_end, ke;
    accel(t0, q, v, tau, stuck, sigma, k1);
    Mask trig = triggered(v, stuck, sigma, &k1);
    if (any(trig, n)) {  // the new torque breaks a stuck joint away at once
      if (!decide(t0, q, v, tau, stuck, sigma, trig)) return false;
      accel(t0, q, v, tau, stuck, sigma, k1);
    }
    double tt = t0;
    int ev = 0;
    int k = 0;
    Vec q1, v1, f_int, d_int;
    while (k < steps) {
      const double target = t0 + (k + 1) * h;
      const double H = target - tt;
      rk4(tt, q, v, tau, stuck, sigma, H, k1, q1, v1, f_int, d_int);
      const bool last = k == steps - 1;
      const bool have_end = any(stuck, n) || !last;
      if (have_end) accel(target, q1, v1, tau, stuck, sigma, k_end);
      trig = triggered(v1, stuck, sigma, have_end ? &k_end : nullptr);
      if (!any(trig, n)) {
        q = q1;
        v = v1;
        tt = target;
        if (have_end) k1 = k_end;
        dry_sum += f_int;
        dist_sum += d_int;
        ++k;
        continue;
      }
      auto c0 = std::chrono::steady_clock::now();
      if (!have_end) accel(target, q1, v1, tau, stuck, sigma, k_end);
      const double hi = locate(tt, q, v, tau, stuck, sigma, H, k1, v1, k_end, trig);
      const double He = hi * H;
      Vec qn, vn;
      rk4(tt, q, v, tau, stuck, sigma, He, k1, qn, vn, f_int, d_int);
      q = qn;
      v = vn;
      tt = tt + He;
      dry_sum += f_int;
      dist_sum += d_int;
      accel(tt, q, v, tau, stuck, sigma, ke);
      trig = triggered(v, stuck, sigma, &ke);
      for (int i = 0; i < n; ++i)
        if (trig[i] && !stuck[i]) v[i] = 0.0;  // a sliding joint reaching rest: exactly at rest
      if (!decide(tt, q, v, tau, stuck, sigma, trig)) return false;
      accel(tt, q, v, tau, stuck, sigma, k1);
      ++ev;
      ++events;
      if (profile)
        time_events += std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
      if (ev > MAX_EVENTS) {
        if (t_end - tt > 1e-9 * T) {  // the rest of the period to the Moreau scheme
          Vec d_rest, f_rest;
          if (!fallback(tt, t_end, q, v, tau, stuck, d_rest, f_rest)) return false;
          dry_sum += f_rest;
          dist_sum += d_rest;
          for (int i = 0; i < n; ++i) sigma[i] = sgn(v[i]);
          decided = false;
        }
        break;
      }
    }
    t = t_end;
    dry_mean = dry_sum / T;
    return true;
  }
};

}  // namespace tdetsm

namespace tdetsm {

// ---------------------------------------------------------------------------------------
// Plant: the Arm behind core.hpp's interface

Plant::Plant(const PlantSpec& spec) : spec_(spec), arm_(new Arm()) {
  arm_->build(spec_);
  arm_->reset(Vec::Zero(spec_.n), Vec::Zero(spec_.n), 0.0);
}

Plant::Plant(const Plant& o) : spec_(o.spec_), arm_(new Arm()) {
  arm_->build(spec_);
  const Arm& a = *o.arm_;
  arm_->t = a.t;
  arm_->q = a.q;
  arm_->v = a.v;
  arm_->sigma = a.sigma;
  arm_->stuck = a.stuck;
  arm_->decided = a.decided;
  arm_->profile = a.profile;
  if (a.has_drive) {
    arm_->th = a.th;
    arm_->w = a.w;
    arm_->msigma = a.msigma;
    arm_->contact = a.contact;
    arm_->mstuck = a.mstuck;
  }
}

Plant::~Plant() = default;

void Plant::reset(const double* q, const double* v, double t) {
  const int n = spec_.n;
  arm_->reset(Eigen::Map<const Eigen::VectorXd>(q, n), Eigen::Map<const Eigen::VectorXd>(v, n), t);
}

bool Plant::period(const double* tau, double* dry) {
  return hold(tau, nullptr, INFINITY, spec_.substeps, spec_.h, dry);
}

bool Plant::hold(const double* u, const double* tau0, double w, int steps, double h, double* dry) {
  const int n = spec_.n;
  Torque d;
  d.u = Eigen::Map<const Eigen::VectorXd>(u, n);
  if (tau0 && std::isfinite(w)) {
    d.loop = true;
    d.tau0 = Eigen::Map<const Eigen::VectorXd>(tau0, n);
    d.t0 = arm_->t;
    d.w = w;
  }
  Vec mean;
  if (!arm_->advance(d, steps, h, mean)) return false;
  for (int i = 0; i < n; ++i) dry[i] = mean[i];
  return true;
}

void Plant::soft_terms(double t, const double* q, const double* v, double* out, const double* w) {
  const int n = spec_.n;
  const Vec qq = Eigen::Map<const Eigen::VectorXd>(q, n),
            vv = Eigen::Map<const Eigen::VectorXd>(v, n);
  const Vec c = arm_->nle(qq, vv);
  const Vec d = arm_->dist.torque(t, qq);
  const double* visc = w ? w : v;  // with a drive train, the motor's viscous friction
  for (int i = 0; i < n; ++i) out[i] = c[i] + arm_->fr.B[i] * visc[i] + d[i];  // (39)
}

const double* Plant::q() const { return arm_->q.data(); }
const double* Plant::v() const { return arm_->v.data(); }
const double* Plant::theta() const { return arm_->has_drive ? arm_->th.data() : arm_->q.data(); }
const double* Plant::omega() const { return arm_->has_drive ? arm_->w.data() : arm_->v.data(); }
bool Plant::has_drive() const { return arm_->has_drive; }
bool Plant::stuck(int i) const { return arm_->stuck[i]; }
double Plant::t() const { return arm_->t; }
long Plant::events() const { return arm_->events; }
long Plant::fallbacks() const { return arm_->fallbacks; }
double Plant::event_seconds() const { return arm_->time_events; }
void Plant::set_profile(bool on) { arm_->profile = on; }

// ---------------------------------------------------------------------------------------
// Loop: simulation.py's loop body, split around the controller

Loop::Loop(const Plant& p, LoopSpec s) : plant(p), spec(std::move(s)) {
  n = plant.n();
  K = static_cast<int>(spec.t.size());
  for (auto* a : {&q, &qd, &y, &tau_cmd, &tau, &soft, &hard, &read}) a->assign(size_t(K) * n, 0.0);
  saturated.assign(size_t(K) * n, 0);
  plant.set_profile(spec.profile);
  const std::vector<double> zero(n, 0.0);
  plant.reset(spec.q0.data(), zero.data(), K ? spec.t[0] : 0.0);
}

bool Loop::fail(int code, int joint, double value) {
  status = code;
  fail_k = k;
  fail_joint = joint;
  fail_value = value;
  K = k;  // nothing after the failed instant
  return false;
}

bool Loop::sense(double* y_out) {
  using clock = std::chrono::steady_clock;
  if (k >= K) return false;
  auto c0 = spec.profile ? clock::now() : clock::time_point();
  const double* qp = plant.q();
  const double* vp = plant.v();
  const int off = k * n;
  // _check: a finite state, the error within divergence_error
  const double* thp = plant.theta();
  const double* wp = plant.omega();
  for (int i = 0; i < n; ++i)
    if (!(std::isfinite(qp[i]) && std::isfinite(vp[i]) && std::isfinite(thp[i]) &&
          std::isfinite(wp[i])))
      return fail(STATE, i, NAN);
  int jmax = 0;
  double emax = -1.0;
  for (int i = 0; i < n; ++i) {
    const double e = std::fabs(spec.q_des[off + i] - qp[i]);
    if (e > emax) {  // the first largest, as np.argmax
      emax = e;
      jmax = i;
    }
  }
  if (emax > spec.divergence_error) return fail(ERROR, jmax, emax);
  const double* pos = spec.on_motor ? thp : qp;  // what the encoder reads
  for (int i = 0; i < n; ++i) {
    q_k[i] = qp[i];
    v_k[i] = vp[i];
    w_k[i] = wp[i];
    read[size_t(off) + i] = pos[i];
  }
  // the sensor's latency: y_k of q(t_{k - latency}), the start pose before the run began
  const int src = std::max(k - spec.latency, 0);
  measure(n, read.data() + size_t(src) * n, spec.noise.empty() ? nullptr : spec.noise.data() + off,
          spec.resolution.data(), y.data() + off);
  for (int i = 0; i < n; ++i) y_out[i] = y[off + i];
  if (spec.profile) time_sensor += std::chrono::duration<double>(clock::now() - c0).count();
  return true;
}

bool Loop::actuate(const double* cmd, double* applied) {
  using clock = std::chrono::steady_clock;
  auto c0 = spec.profile ? clock::now() : clock::time_point();
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(cmd[i])) return fail(TORQUE, i, NAN);
  const int off = k * n;
  for (int i = 0; i < n; ++i) {
    const double lim = spec.torque_limit[i];
    applied[i] = std::min(std::max(cmd[i], -lim), lim);
  }
  const double te0 = plant.event_seconds();
  double dry[MAXJ];
  if (!(spec.held() ? plant.period(applied, dry) : hold_delayed(applied, dry)))
    return fail(FRICTION, -1, NAN);
  auto c1 = spec.profile ? clock::now() : clock::time_point();
  double s_k[MAXJ];
  plant.soft_terms(spec.t[k], q_k, v_k, s_k, plant.has_drive() ? w_k : nullptr);
  for (int i = 0; i < n; ++i) {
    q[off + i] = q_k[i];
    qd[off + i] = v_k[i];
    tau_cmd[off + i] = cmd[i];
    tau[off + i] = applied[i];
    soft[off + i] = s_k[i];
    hard[off + i] = dry[i];
    saturated[off + i] = applied[i] != cmd[i];
  }
  ++k;
  if (spec.profile) {
    const double ev = plant.event_seconds() - te0;
    time_plant += std::chrono::duration<double>(c1 - c0).count() - ev;
    time_events += ev;
    time_log += std::chrono::duration<double>(clock::now() - c1).count();
  }
  return true;
}

// PyLoop._hold_delayed: the period in the pieces of the actuator's delay, each felt through
// the torque loop; dry is the period's mean
bool Loop::hold_delayed(const double* applied, double* dry) {
  static const double zero[MAXJ] = {};
  auto command = [&](int j) -> const double* {  // tau_j as applied (zero before the start)
    return j == k ? applied : j >= 0 ? tau.data() + size_t(j) * n : zero;
  };
  struct Piece {
    const double* u;
    int steps;
    double h;
  };
  Piece pieces[2];
  int count = 0;
  if (spec.early_steps > 0)
    pieces[count++] = {command(k - spec.lag - 1), spec.early_steps, spec.early_h};
  pieces[count++] = {command(k - spec.lag), spec.late_steps, spec.late_h};
  const bool loop = spec.bandwidth < INFINITY;
  double sum[MAXJ] = {}, length = 0.0, part[MAXJ];
  for (int p = 0; p < count; ++p) {
    const Piece& pc = pieces[p];
    if (!plant.hold(pc.u, loop ? felt : nullptr, spec.bandwidth, pc.steps, pc.h, part))
      return false;
    const double T = pc.steps * pc.h;
    const double decay = loop ? std::exp(-spec.bandwidth * T) : 0.0;
    for (int i = 0; i < n; ++i) {
      sum[i] += part[i] * T;
      felt[i] = loop ? pc.u[i] + (felt[i] - pc.u[i]) * decay : pc.u[i];  // Actuator.settle
    }
    length += T;
  }
  for (int i = 0; i < n; ++i) dry[i] = sum[i] / length;
  return true;
}

// ---------------------------------------------------------------------------------------
// ClosedLoop and the batch

ClosedLoop::ClosedLoop(Loop& l, TDEController& c) : loop(l), ctrl(c) {
  if (c.g.n != l.n)
    throw std::invalid_argument("the controller has " + std::to_string(c.g.n) +
                                " joints, the loop " + std::to_string(l.n));
  for (auto* a : {&n_hat, &injection, &correction, &s}) a->assign(size_t(l.K) * l.n, 0.0);
}

namespace {

// The compiled TDEController as a controller of run_periods, logging its terms into the
// ClosedLoop's arrays (K x n)
struct Compiled {
  struct Plant {};  // nothing to let go of while the plant steps
  ClosedLoop& c;
  const double* prev = nullptr;  // tau_{t-L} as applied; none before the first period
  double last[MAXJ];

  bool step(int, const double* y, const double* q_d, const double* qd_d, const double* qdd_d,
            double* cmd) {
    using clock = std::chrono::steady_clock;
    const bool prof = c.loop.spec.profile;
    auto c0 = prof ? clock::now() : clock::time_point();
    c.ctrl.step(y, q_d, qd_d, qdd_d, prev, cmd);
    if (prof) c.time_controller += std::chrono::duration<double>(clock::now() - c0).count();
    return true;
  }
  void after(int k, const double* applied) {
    const int n = c.loop.n, off = k * n;
    for (int i = 0; i < n; ++i) {
      c.n_hat[off + i] = c.ctrl.n_hat[i];
      c.injection[off + i] = c.ctrl.injection[i];
      c.correction[off + i] = c.ctrl.correction[i];
      c.s[off + i] = c.ctrl.s[i];
      last[i] = applied[i];
    }
    prev = last;
  }
  void sensed(const double*) {}
};

}  // namespace

void ClosedLoop::run() {
  double y[MAXJ];
  if (!loop.sense(y)) return;
  ctrl.reset(y);
  Compiled compiled{*this};
  run_periods(loop, compiled, y);
}

}  // namespace tdetsm
