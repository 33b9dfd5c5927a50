// Joint friction, compiled: the Stribeck level and the set-valued friction impulse of one step,
// the same algorithm as friction.py (FrictionSolver.solve), operation for operation.
#pragma once

#include <cmath>
#include <vector>

#include "controller.hpp"  // MAXJ

namespace tdetsm {

inline double sgn(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : x); }  // np.sign

// The convex fallback's tolerance, relative to the step's impulse scale (the largest of
// |M v_free| and h F_s): where round-off leaves every assignment of modes inconsistent by a
// hair (a joint at the very edge of sticking: its stuck impulse over its bound, its sliding
// velocity of the wrong sign, by a few ulps each), the least inconsistent assignment is the
// strictly convex problem's one solution.  Without it such a step failed on some CPUs and not
// on others (glibc's FMA kernels round exp differently).  friction.py reads it from here.
constexpr double CONVEX_TOLERANCE = 1e-10;

struct Friction {
  int n = 0;
  double B[MAXJ], Fc[MAXJ], Fs[MAXJ], vs[MAXJ];  // viscous, Coulomb, breakaway, Stribeck speed
  bool stribeck = false;                         // some joint has F_s > F_c

  // the levels of n joints (friction.py's JointFriction)
  void set(int joints, const double* B_, const double* Fc_, const double* Fs_, const double* vs_) {
    n = joints;
    stribeck = false;
    for (int i = 0; i < n; ++i) {
      B[i] = B_[i], Fc[i] = Fc_[i], Fs[i] = Fs_[i], vs[i] = vs_[i];
      stribeck = stribeck || Fs[i] > Fc[i];
    }
  }

  // F(v) = F_c + (F_s - F_c) exp(-(v / v_s)^2), the level of a sliding joint, N m
  double level(int i, double v) const {
    if (!stribeck) return Fc[i];
    const double x = v / vs[i];
    return Fc[i] + (Fs[i] - Fc[i]) * std::exp(-x * x);
  }
};

// Solve A x = b for a small symmetric positive-definite A (closed forms for 1 and 2 unknowns,
// Cholesky beyond), as friction.py's _solve_spd.
inline void solve_spd(int m, const double A[MAXJ][MAXJ], const double* b, double* x) {
  if (m == 1) {
    x[0] = b[0] / A[0][0];
    return;
  }
  if (m == 2) {
    const double a = A[0][0], c = A[0][1], d = A[1][1];
    const double det = a * d - c * c;
    x[0] = (d * b[0] - c * b[1]) / det;
    x[1] = (a * b[1] - c * b[0]) / det;
    return;
  }
  double Lc[MAXJ][MAXJ] = {};
  for (int i = 0; i < m; ++i)
    for (int j = 0; j <= i; ++j) {
      double acc = 0.0;
      for (int k = 0; k < j; ++k) acc += Lc[i][k] * Lc[j][k];
      acc = A[i][j] - acc;
      Lc[i][j] = i == j ? std::sqrt(acc) : acc / Lc[j][j];
    }
  double z[MAXJ];
  for (int i = 0; i < m; ++i) {
    double acc = 0.0;
    for (int k = 0; k < i; ++k) acc += Lc[i][k] * z[k];
    z[i] = (b[i] - acc) / Lc[i][i];
  }
  for (int i = m - 1; i >= 0; --i) {
    double acc = 0.0;
    for (int k = i + 1; k < m; ++k) acc += Lc[k][i] * x[k];
    x[i] = (z[i] - acc) / Lc[i][i];
  }
}

// The friction impulse of one step of length h (friction.py's module docstring).
struct FrictionSolver {
  int n = 0;
  double hB[MAXJ], hFs[MAXJ], hFc[MAXJ], hdF[MAXJ], inv_vs[MAXJ];
  bool smooth[MAXJ];  // no dry friction: no mode, never stuck (friction.py's `smooth`)

  FrictionSolver() = default;
  FrictionSolver(const Friction& f, double h) : n(f.n) {
    for (int i = 0; i < n; ++i) {
      hB[i] = h * f.B[i];
      hFs[i] = h * f.Fs[i];
      hFc[i] = h * f.Fc[i];
      hdF[i] = h * (f.Fs[i] - f.Fc[i]);
      inv_vs[i] = 1.0 / f.vs[i];
      smooth[i] = f.Fs[i] == 0.0 && f.Fc[i] == 0.0;
    }
  }

  // v: velocity at the start of the step; v_free: at its end without friction; M: M(q), only
  // the upper triangle read (row-major, n x n); stuck: joints at rest after the last step.
  // Out: v_next (exactly 0 on stuck joints), the dry and viscous impulses.  False when no
  // consistent set of modes exists.  fixed: the convex fallback alone (friction.py's `fixed`).
  bool solve(const double* v, const double* v_free, const double* M, const bool* stuck,
             double* v_next, double* p_dry, double* p_visc, bool fixed = false) const {
    double Ms[MAXJ][MAXJ], Mvf[MAXJ], h_slide[MAXJ], sgn_v[MAXJ], p[MAXJ];
    bool keeps[MAXJ];
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) Ms[i][j] = i <= j ? M[i * n + j] : M[j * n + i];
    for (int i = 0; i < n; ++i) {
      double acc = 0.0;
      for (int j = 0; j < n; ++j) acc += Ms[i][j] * v_free[j];
      Mvf[i] = acc;
      const double x = v[i] * inv_vs[i];
      h_slide[i] = hdF[i] != 0.0 ? hFc[i] + hdF[i] * std::exp(-x * x) : hFc[i];
      keeps[i] = !stuck[i] && v[i] != 0.0;
      sgn_v[i] = v[i] > 0.0 ? 1.0 : -1.0;
    }
    // the dry-friction bound of joint i in mode m; fixed: the same whatever the mode
    auto level = [&](int i, double m, bool fixed) {
      return (keeps[i] && (fixed || m == sgn_v[i])) ? h_slide[i] : hFs[i];
    };
    // v_next and p for given modes (0 stuck, +1 / -1 sliding that way); true when consistent
    auto attempt = [&](const double* mode, bool fixed, bool* bad) {
      int S[MAXJ], m = 0;
      for (int i = 0; i < n; ++i) {
        v_next[i] = 0.0;
        if (mode[i] != 0.0) S[m++] = i;
      }
      if (m > 0) {
        double A[MAXJ][MAXJ], rhs[MAXJ], x[MAXJ];
        for (int a = 0; a < m; ++a) {
          const int i = S[a];
          rhs[a] = Mvf[i] - mode[i] * level(i, mode[i], fixed);
          for (int b = 0; b < m; ++b) A[a][b] = Ms[i][S[b]] + (a == b ? hB[i] : 0.0);
        }
        solve_spd(m, A, rhs, x);
        for (int a = 0; a < m; ++a) v_next[S[a]] = x[a];
      }
      bool ok = true;
      for (int i = 0; i < n; ++i) {
        double acc = 0.0;
        for (int j = 0; j < n; ++j) acc += Ms[i][j] * v_next[j];
        p[i] = acc - Mvf[i];
        bad[i] = mode[i] != 0.0 ? v_next[i] * mode[i] <= 0.0 && !smooth[i]
                                : std::fabs(p[i]) > level(i, 0.0, fixed);
        ok = ok && !bad[i];
      }
      return ok;
    };
    // how far an assignment is from consistent, in impulse units (friction.py's violation),
    // after attempt() has set v_next and p for it
    auto violation = [&](const double* mode, bool fixed) {
      double worst = 0.0;
      for (int i = 0; i < n; ++i) {
        double x;
        if (mode[i] != 0.0)
          x = smooth[i] ? 0.0 : -v_next[i] * mode[i] * Ms[i][i];
        else
          x = std::fabs(p[i]) - level(i, 0.0, fixed);
        worst = x > worst ? x : worst;  // Python's max(worst, x)
      }
      return worst;
    };
    auto finish = [&]() {
      for (int i = 0; i < n; ++i) {
        p_visc[i] = -hB[i] * v_next[i];
        p_dry[i] = p[i] - p_visc[i];
      }
      return true;
    };
    auto search = [&](bool fixed) {
      // warm start from the last step's modes, then flip every inconsistent joint
      double mode[MAXJ];
      bool bad[MAXJ];
      for (int i = 0; i < n; ++i)
        mode[i] = smooth[i] ? 1.0 : stuck[i] ? 0.0 : (v[i] > 0.0 ? 1.0 : (v[i] < 0.0 ? -1.0 : 0.0));
      std::vector<std::vector<double>> seen;
      for (int it = 0; it < 50; ++it) {  // ACTIVE_SET_MAX_ITER
        if (attempt(mode, fixed, bad)) return true;
        seen.emplace_back(mode, mode + n);
        for (int i = 0; i < n; ++i)
          if (bad[i]) mode[i] = mode[i] != 0.0 ? 0.0 : (p[i] > 0.0 ? -1.0 : 1.0);
        bool repeat = false;
        for (const auto& s : seen) {
          bool same = true;
          for (int i = 0; i < n && same; ++i) same = s[i] == mode[i];
          repeat = repeat || same;
        }
        if (repeat) break;
      }
      // the flips went round in a circle: every assignment of modes to the joints with dry
      // friction (the others slide, +1), in itertools.product's order over (0, +1, -1), the
      // first consistent one
      long total = 1;
      for (int i = 0; i < n; ++i) total *= smooth[i] ? 1 : 3;
      const double values[3] = {0.0, 1.0, -1.0};
      double least = INFINITY, least_mode[MAXJ];
      bool have = false;
      for (long c = 0; c < total; ++c) {
        long r = c;
        for (int i = n - 1; i >= 0; --i) {
          if (smooth[i]) continue;
          mode[i] = values[r % 3];
          r /= 3;
        }
        if (attempt(mode, fixed, bad)) return true;
        if (fixed) {
          const double x = violation(mode, fixed);
          if (x < least) {
            least = x;
            have = true;
            for (int i = 0; i < n; ++i) least_mode[i] = mode[i];
          }
        }
      }
      // the convex problem has one solution: round-off alone can leave every assignment
      // inconsistent, and then by a hair (friction.py's CONVEX_TOLERANCE)
      double scale = 0.0;
      for (int i = 0; i < n; ++i) {
        const double a = std::fabs(Mvf[i]);
        scale = a > scale ? a : scale;
      }
      for (int i = 0; i < n; ++i) scale = hFs[i] > scale ? hFs[i] : scale;
      if (have && least <= CONVEX_TOLERANCE * scale) {
        attempt(least_mode, fixed, bad);
        return true;
      }
      return false;
    };
    // no consistent modes with the hysteresis: fix each joint's bound whatever its mode (a
    // strictly convex problem, one solution; friction.py's solve)
    if ((!fixed && search(false)) || search(true)) return finish();
    return false;
  }
};

}  // namespace tdetsm
