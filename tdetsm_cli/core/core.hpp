// The compiled core's interface: the plant, the sensor, the loop around a controller and the
// batch entry point.  Nothing here names Pinocchio: the dynamics live behind `Plant` in
// plant.cpp, so the bindings (bindings.cpp) and the controller compile without it.
//
// The codes below are the one definition of the boundary: the Python layer (compiled.py)
// reads them from the extension module (tdetsm_cli._core), it never restates them.
#pragma once

#include <cmath>
#include <memory>
#include <vector>

#include "controller.hpp"  // MAXJ, TDEController

namespace tdetsm {

// How a run ended.  FINISHED ran to the last instant; the others stopped it at fail_k.
enum Status : int {
  FINISHED = 0,
  STATE = 1,     // the state is not finite
  ERROR = 2,     // the tracking error passed divergence_error
  TORQUE = 3,    // the controller's torque is not finite
  FRICTION = 4,  // the friction impulse found no consistent stick/slip modes
};
constexpr const char* STATUS_NAMES[] = {"finished", "state", "error", "torque", "friction"};
constexpr int N_STATUS = 5;

// The joint types the plant takes, by Pinocchio's JointModel shortname(); a joint's code is
// its index here.  0-2 revolute about x/y/z, 3 revolute about an axis, 4-6 prismatic along
// x/y/z, 7 prismatic along an axis.
constexpr const char* JOINT_TYPES[] = {
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"};
constexpr int N_JOINT_TYPES = 8;

// Disturbance term kinds (disturbance.py's classes): spring tau = a (q - b); sine tau =
// a sin(2 pi f t + phi); constant tau = a.  TERM_SLOTS names the field of each class that fills
// a slot (a, b: per joint; f, phi: numbers; "" leaves it at zero): compiled.py lays a term out
// by this table alone.
constexpr const char* TERM_KINDS[] = {"Spring", "Sine", "Constant"};
constexpr int N_TERM_KINDS = 3;
constexpr const char* TERM_SLOT_NAMES[] = {"a", "b", "f", "phi"};
constexpr const char* TERM_SLOTS[N_TERM_KINDS][4] = {
    {"stiffness", "rest", "", ""}, {"amplitude", "", "frequency", "phase"}, {"value", "", "", ""}};

// The event plant's constants (plant.cpp, and its Python reference eventplant.py, which reads
// them from here).
constexpr int MAX_EVENTS = 40;  // per advance (a period, or a piece of a delayed one); past it,
// the Moreau scheme (a rigid arm) or mode changes at step ends only (a drive train)
constexpr double DECIDE_STEP = 1e-6;  // s, the short step of the mode decision: long enough
// that the impulses (~ h F_s) stand far above the round-off of M v (~1e-16 |M v|), short enough
// that no sliding joint can stop in it unless it is at rest already
constexpr int LOCATE_ITER = 60;      // most evaluations to locate one event to 1e-10 of the step
constexpr int FALLBACK_STEPS = 100;  // Moreau steps per remaining period in a fallback

// Everything that defines an arm and its plant, flat arrays of n joints (T terms):
// joint_type (n), parent (n, 0 = the world), axis (n x 3), placement in the parent (n x 12:
// R row-major, then p), inertia (n x 13: mass, lever (3), inertia about the centre of mass,
// row-major (9)), armature (n), gravity (3); friction B, Fc, Fs, vs (n each); disturbance
// term_kind (T), term_a, term_b (T x n), term_f, term_phi (T); the step h and the steps per
// control period.
struct PlantSpec {
  int n = 0;
  std::vector<int> joint_type, parent;
  std::vector<double> axis, placement, inertia, armature, gravity;
  std::vector<double> B, Fc, Fs, vs;
  std::vector<int> term_kind;
  std::vector<double> term_a, term_b, term_f, term_phi;
  double h = 0.0;
  int substeps = 1;
  // the drive train (drivetrain.py; empty: none): stiffness K, backlash (the whole gap), the
  // motor's inertia at the link J = N^2 J_m, damping D, n each
  std::vector<double> drive_stiffness, drive_backlash, drive_inertia, drive_damping;
};

struct Arm;  // plant.cpp: the model, its data and the stick/slip state

// The arm under friction and disturbance, integrated by RK4 between stick/slip events
// (eventplant.py).  A copy is a new plant of the same spec in the same state.
class Plant {
 public:
  explicit Plant(const PlantSpec& spec);  // throws std::invalid_argument on a bad model
  Plant(const Plant& other);
  Plant& operator=(const Plant&) = delete;
  ~Plant();

  int n() const { return spec_.n; }
  const PlantSpec& spec() const { return spec_; }
  void reset(const double* q, const double* v, double t);
  // Hold tau over one control period (substeps steps of h); the period's mean dry friction
  // torque into dry (n).  False when the friction impulse found no consistent modes.
  bool period(const double* tau, double* dry);
  // Hold u over `steps` steps of h (a piece of a period, actuator.py), felt through a torque
  // loop of bandwidth w from the torque tau0 (tau0 null or w infinite: u itself); the mean dry
  // friction torque over the piece into dry (n).
  bool hold(const double* u, const double* tau0, double w, int steps, double h, double* dry);
  // C(q, v) v + G(q) + B v + tau_d(t, q): the soft terms at a state (eq. 39), into out (n)
  // (w: the motor's velocity with a drive train, whose viscous friction is the motor's)
  void soft_terms(double t, const double* q, const double* v, double* out,
                  const double* w = nullptr);
  const double* q() const;
  const double* v() const;
  const double* theta() const;  // the motor's angle at the link (q without a drive train)
  const double* omega() const;  // its speed (v without a drive train)
  bool has_drive() const;
  bool stuck(int i) const;
  double t() const;
  long events() const;
  long fallbacks() const;
  double event_seconds() const;  // time spent on events, when profiling
  void set_profile(bool on);

 private:
  PlantSpec spec_;
  std::unique_ptr<Arm> arm_;
};

// y = Q(q + noise), Q(x) = r round(x / r) per joint, r = 0 unquantized (sensors.py)
inline void measure(int n, const double* q, const double* noise, const double* resolution,
                    double* y) {
  for (int i = 0; i < n; ++i) {
    double yi = q[i];
    if (noise) yi = yi + noise[i];
    const double r = resolution[i];
    y[i] = r > 0.0 ? std::nearbyint(yi / r) * r : yi;
  }
}

// One run's data besides its plant: the instants (K), the reference (K x n each), the start,
// the sensor noise (K x n, or empty for none) and resolution (n), the torque limits (n).
// The timing (actuator.py's Schedule, decided in Python): the sensor's latency in periods; the
// actuator's delay, `lag` whole periods, then a period stepped as an early piece (early_steps
// of early_h, feeling tau_{k-lag-1}; none when early_steps = 0) and a late one (late_steps of
// late_h, feeling tau_{k-lag}); the torque loop's bandwidth (inf: none).  held(): the actuator is
// the ideal zero-order hold.
struct LoopSpec {
  std::vector<double> t, q_des, qd_des, qdd_des, q0, noise, resolution, torque_limit;
  double divergence_error = 0.0;
  bool profile = false;
  int latency = 0, lag = 0, early_steps = 0, late_steps = 0;
  bool on_motor = false;  // the encoder reads the motor (a drive train, sensor.at = "motor")
  double early_h = 0.0, late_h = 0.0, bandwidth = INFINITY;
  bool held() const { return lag == 0 && early_steps == 0 && !(bandwidth < INFINITY); }
};

// The loop of simulation.py split around the controller, one control instant at a time:
//   sense():    check the state (finite, error within divergence_error), measure y_k
//   actuate():  check the controller's torque, saturate it, hold it over the period, log
// Any controller can sit between the two: the compiled TDEController (ClosedLoop below) or a
// Python object (simulation.py drives it).  The loop owns its own copy of the plant.
class Loop {
 public:
  Loop(const Plant& plant, LoopSpec spec);
  bool sense(double* y);                             // false: stopped (status) or done
  bool actuate(const double* tau_cmd, double* tau);  // false: stopped (status)
  bool done() const { return k >= K; }

  int n, K, k = 0;
  int status = FINISHED, fail_k = -1, fail_joint = -1;
  double fail_value = 0.0;
  // the log (K x n): true state, measurement, commanded and applied torque, soft terms,
  // the period's mean dry friction, saturation
  std::vector<double> q, qd, y, tau_cmd, tau, soft, hard;
  std::vector<double> read;  // the positions the encoder read (K x n), for its latency
  std::vector<unsigned char> saturated;
  double time_sensor = 0.0, time_plant = 0.0, time_events = 0.0, time_log = 0.0;
  Plant plant;
  LoopSpec spec;

 private:
  bool fail(int code, int joint, double value);
  bool hold_delayed(const double* applied, double* dry);  // the period through the actuator
  double q_k[MAXJ], v_k[MAXJ], w_k[MAXJ];
  double felt[MAXJ] = {};  // the torque the arm feels, behind the torque loop
};

// A Loop closed by the compiled controller: the whole run in C++, as simulation.py's driver
// does with a Python controller.  Logs the controller's terms (K x n each).
class ClosedLoop {
 public:
  ClosedLoop(Loop& loop, TDEController& ctrl);
  void run();
  Loop& loop;
  TDEController& ctrl;
  std::vector<double> n_hat, injection, correction, s;
  double time_controller = 0.0;
};

// The loop of simulation.py's docstring, written once for every controller: from the
// measurement y_k already sensed, the controller's torque command, the plant's period through
// the actuator, the controller's terms, the next measurement; until the run ends or stops.
// A controller C of this loop has
//   bool step(int k, const double* y, const double* q_d, const double* qd_d,
//             const double* qdd_d, double* cmd)   the command of period k; false: it failed
//   void after(int k, const double* applied)       period k's applied torque; log its terms
//   void sensed(const double* y)                   the next measurement
// and C::Plant, a guard held while the plant steps (a Python controller's: the GIL released).
// ClosedLoop runs the compiled TDEController through it; bindings.cpp's Loop.drive a Python
// object.  Returns the periods run.
template <class C>
int run_periods(Loop& loop, C& c, double* y) {
  const int n = loop.n, k0 = loop.k;
  double cmd[MAXJ], applied[MAXJ];
  while (true) {
    const int k = loop.k, off = k * n;
    if (!c.step(k, y, loop.spec.q_des.data() + off, loop.spec.qd_des.data() + off,
                loop.spec.qdd_des.data() + off, cmd))
      break;
    bool ok;
    {
      typename C::Plant guard;
      ok = loop.actuate(cmd, applied);
    }
    if (!ok) break;
    c.after(k, applied);
    if (!loop.sense(y)) break;
    c.sensed(y);
  }
  return loop.k - k0;
}

}  // namespace tdetsm
