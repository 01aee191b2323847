// Closed-loop inverse dynamics of the 3-RRS manipulator with Pinocchio: an independent
// cross-check of rrs3's virtual-work torques, and a benchmark of the same computation.
//
// The mechanism is cut at the three spherical joints, which leaves a tree of 12 degrees of
// freedom: per leg i a revolute joint about the axis Z(α_i)·ŷ at B_i (coordinate θ_i, the lower
// link), a revolute joint about the parallel axis at the elbow (coordinate φ_i − θ_i, the upper
// link), and the platform (with the payload, if any) as a free flyer. The cut spherical joints
// become 9 constraints: the sphere centre at the tip of each upper link coincides with the
// platform corner p·(cos α_i, sin α_i, 0) in uvw. With the joint states (q, v, a) given:
//
//   τ_tree = RNEA(q, v, a, gravity, external force at O7)        (12)
//   J_c    = rows of (J_leg tip − J_platform corner), linear part (9 × 12)
//   [J_cᵀ  Sᵀ] [λ; τ] = τ_tree                                   (12 × 12, partial-pivot LU)
//
// where S selects the three θ coordinates: τ are the actuator torques, λ the 9 forces at the
// spherical joints. One call of `closed_loop_torques` is what is timed.
//
// The links' rotational inertia is given only about the joint direction (SPEC §2.1); each link
// turns about that fixed direction, so its other principal moments change no torque (they are
// set to those of a thin rod along the link: 0.1·I across, I about the joint and the normal).
//
// Usage: rrs3_pinocchio STATES.txt [--check] [--batches N] [--batch-seconds S]
// STATES.txt is written by `cargo run --release --example pinocchio_states` (format in that
// file). Every state is checked: the handed joint states must satisfy the cut constraints
// (positions, velocities and accelerations), and Pinocchio's torques must equal rrs3's to
// 1e-9 relative (the largest |Δτ_i| over the largest |τ_i|). Any failure exits with status 1.
// Without --check the first state (the one `rrs3 bench` times) is then timed: median time per
// call over batches, also of the three parts separately. The last line is JSON.

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <Eigen/LU>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {

constexpr double kTorqueTol = 1e-9;       // relative, on the largest torque of the state
constexpr double kPositionTol = 1e-10;    // m, cut constraint at position level
constexpr double kVelocityTol = 1e-10;    // m/s
constexpr double kAccelerationTol = 1e-9; // m/s²
constexpr double kOmegaTol = 1e-12;       // rad/s, ω against the Euler-rate formula

struct Body {
  double mass;
  Vector3d com;   // uvw (m)
  Matrix3d inertia; // about the centre of mass, uvw (kg·m²)
};

struct State {
  std::string label, mode;
  double q[12], qd[12], qdd[12];  // θ1..3, φ1..3, O7, ψx, ψy, ψz (φ absolute)
  Vector3d omega, alpha;
  Vector3d tau;  // rrs3
};

struct Mechanism {
  std::string name;
  double gravity = 0, b = 0, p = 0, l1 = 0, l2 = 0;
  double m1 = 0, d1 = 0, i1 = 0, m2 = 0, d2 = 0, i2 = 0;
  std::vector<Body> bodies;
  Vector3d force = Vector3d::Zero();
  std::vector<State> states;
};

[[noreturn]] void fail(const std::string &what) {
  std::fprintf(stderr, "rrs3_pinocchio: %s\n", what.c_str());
  std::exit(2);
}

std::vector<double> numbers(std::istringstream &in, size_t n, const std::string &key, int line) {
  std::vector<double> v(n);
  for (size_t k = 0; k < n; ++k)
    if (!(in >> v[k])) fail("line " + std::to_string(line) + ": '" + key + "' needs " + std::to_string(n) + " numbers");
  std::string extra;
  if (in >> extra) fail("line " + std::to_string(line) + ": '" + key + "' has more than " + std::to_string(n) + " numbers");
  return v;
}

std::vector<Mechanism> read_states(const std::string &path) {
  std::ifstream file(path);
  if (!file) fail("cannot read " + path);
  std::vector<Mechanism> out;
  std::string text;
  int line = 0;
  State *st = nullptr;
  while (std::getline(file, text)) {
    ++line;
    if (text.empty() || text[0] == '#') continue;
    std::istringstream in(text);
    std::string key;
    in >> key;
    if (key == "model") {
      out.emplace_back();
      in >> out.back().name;
      continue;
    }
    if (out.empty()) fail("line " + std::to_string(line) + ": '" + key + "' before any 'model'");
    Mechanism &m = out.back();
    auto get = [&](size_t n) { return numbers(in, n, key, line); };
    if (key == "gravity") {
      m.gravity = get(1)[0];
    } else if (key == "geometry") {
      auto v = get(4);
      m.b = v[0], m.p = v[1], m.l1 = v[2], m.l2 = v[3];
    } else if (key == "lower") {
      auto v = get(3);
      m.m1 = v[0], m.d1 = v[1], m.i1 = v[2];
    } else if (key == "upper") {
      auto v = get(3);
      m.m2 = v[0], m.d2 = v[1], m.i2 = v[2];
    } else if (key == "body") {
      auto v = get(10);
      Matrix3d i;
      i << v[4], v[7], v[8], v[7], v[5], v[9], v[8], v[9], v[6];
      m.bodies.push_back({v[0], Vector3d(v[1], v[2], v[3]), i});
    } else if (key == "force") {
      auto v = get(3);
      m.force = Vector3d(v[0], v[1], v[2]);
    } else if (key == "state") {
      m.states.emplace_back();
      st = &m.states.back();
      if (!(in >> st->label >> st->mode)) fail("line " + std::to_string(line) + ": 'state' needs a label and a mode");
    } else if (key == "q" || key == "qd" || key == "qdd") {
      if (!st) fail("line " + std::to_string(line) + ": '" + key + "' outside a state");
      auto v = get(12);
      double *dst = key == "q" ? st->q : key == "qd" ? st->qd : st->qdd;
      std::copy(v.begin(), v.end(), dst);
    } else if (key == "omega" || key == "alpha" || key == "tau") {
      if (!st) fail("line " + std::to_string(line) + ": '" + key + "' outside a state");
      auto v = get(3);
      Vector3d &dst = key == "omega" ? st->omega : key == "alpha" ? st->alpha : st->tau;
      dst = Vector3d(v[0], v[1], v[2]);
    } else if (key == "end") {
      st = nullptr;
    } else {
      fail("line " + std::to_string(line) + ": unknown record '" + key + "'");
    }
  }
  if (out.empty() || out[0].states.empty()) fail(path + " holds no state");
  return out;
}

Matrix3d rot_x(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitX()).toRotationMatrix(); }
Matrix3d rot_y(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitY()).toRotationMatrix(); }
Matrix3d rot_z(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitZ()).toRotationMatrix(); }

// The cut tree of one mechanism and the indices the closed-loop solve needs.
struct CutTree {
  pin::Model model;
  pin::JointIndex theta[3], elbow[3], platform;
  pin::FrameIndex leg_tip[3], corner[3];
  Eigen::Index theta_v[3];  // column of θ_i in v
};

CutTree build(const Mechanism &m) {
  CutTree t;
  pin::Model &model = t.model;
  model.gravity = pin::Motion(Vector3d(0, 0, -m.gravity), Vector3d::Zero());
  auto link = [](double mass, double d, double i) {
    return pin::Inertia(mass, Vector3d(d, 0, 0), Vector3d(0.1 * i, i, i).asDiagonal().toDenseMatrix());
  };
  for (int i = 0; i < 3; ++i) {
    const double a = 2.0 * M_PI * i / 3.0;
    const Matrix3d rz = rot_z(a);
    const std::string n = std::to_string(i + 1);
    // Local x radial, y the joint axis Z(α)·ŷ: a rotation θ about y takes x to
    // (cos θ, 0, −sin θ), the lower link's direction (SPEC §2.1).
    t.theta[i] = model.addJoint(0, pin::JointModelRY(), pin::SE3(rz, rz * Vector3d(m.b, 0, 0)), "theta_" + n);
    model.appendBodyToJoint(t.theta[i], link(m.m1, m.d1, m.i1), pin::SE3::Identity());
    t.elbow[i] = model.addJoint(t.theta[i], pin::JointModelRY(), pin::SE3(Matrix3d::Identity(), Vector3d(m.l1, 0, 0)), "elbow_" + n);
    model.appendBodyToJoint(t.elbow[i], link(m.m2, m.d2, m.i2), pin::SE3::Identity());
    t.leg_tip[i] = model.addFrame(pin::Frame("leg_sphere_" + n, t.elbow[i], pin::SE3(Matrix3d::Identity(), Vector3d(m.l2, 0, 0)), pin::OP_FRAME));
  }
  t.platform = model.addJoint(0, pin::JointModelFreeFlyer(), pin::SE3::Identity(), "platform");
  for (const Body &b : m.bodies) model.appendBodyToJoint(t.platform, pin::Inertia(b.mass, b.com, b.inertia), pin::SE3::Identity());
  for (int i = 0; i < 3; ++i) {
    const double a = 2.0 * M_PI * i / 3.0;
    t.corner[i] = model.addFrame(pin::Frame("platform_sphere_" + std::to_string(i + 1), t.platform,
                                            pin::SE3(Matrix3d::Identity(), Vector3d(m.p * std::cos(a), m.p * std::sin(a), 0)), pin::OP_FRAME));
  }
  for (int i = 0; i < 3; ++i) t.theta_v[i] = model.joints[t.theta[i]].idx_v();
  return t;
}

// Pinocchio's (q, v, a) of a state, and the external force in the platform joint's frame.
struct TreeState {
  Eigen::VectorXd q, v, a;
  std::vector<pin::Force> fext;
};

TreeState tree_state(const CutTree &t, const Mechanism &m, const State &s) {
  const pin::Model &model = t.model;
  TreeState ts{Eigen::VectorXd::Zero(model.nq), Eigen::VectorXd::Zero(model.nv), Eigen::VectorXd::Zero(model.nv),
               std::vector<pin::Force>(model.njoints, pin::Force::Zero())};
  for (int i = 0; i < 3; ++i) {
    const auto &jt = model.joints[t.theta[i]];
    const auto &je = model.joints[t.elbow[i]];
    ts.q[jt.idx_q()] = s.q[i];
    ts.v[jt.idx_v()] = s.qd[i];
    ts.a[jt.idx_v()] = s.qdd[i];
    // The elbow joint's coordinate is the upper link's angle relative to the lower link.
    ts.q[je.idx_q()] = s.q[3 + i] - s.q[i];
    ts.v[je.idx_v()] = s.qd[3 + i] - s.qd[i];
    ts.a[je.idx_v()] = s.qdd[3 + i] - s.qdd[i];
  }
  const Matrix3d r = rot_x(s.q[9]) * rot_y(s.q[10]) * rot_z(s.q[11]);
  const Vector3d o7(s.q[6], s.q[7], s.q[8]), o7d(s.qd[6], s.qd[7], s.qd[8]), o7dd(s.qdd[6], s.qdd[7], s.qdd[8]);
  const auto &jp = model.joints[t.platform];
  const Eigen::Quaterniond quat(r);
  ts.q.segment<3>(jp.idx_q()) = o7;
  ts.q.segment<4>(jp.idx_q() + 3) = quat.coeffs();  // x, y, z, w
  // Free-flyer velocity and acceleration: the spatial velocity in the platform frame and its
  // time derivative (v_b = Rᵀ Ȯ7, ω_b = Rᵀ ω, v̇_b = Rᵀ Ö7 − ω_b × v_b, ω̇_b = Rᵀ α).
  const Vector3d vb = r.transpose() * o7d, wb = r.transpose() * s.omega;
  ts.v.segment<3>(jp.idx_v()) = vb;
  ts.v.segment<3>(jp.idx_v() + 3) = wb;
  ts.a.segment<3>(jp.idx_v()) = r.transpose() * o7dd - wb.cross(vb);
  ts.a.segment<3>(jp.idx_v() + 3) = r.transpose() * s.alpha;
  ts.fext[t.platform] = pin::Force(r.transpose() * m.force, Vector3d::Zero());  // at O7
  return ts;
}

// Workspace of the timed call (sized once; nothing allocates inside the call).
struct Work {
  pin::Data data;
  pin::Data::Matrix6x j_tip, j_corner;
  Eigen::Matrix<double, 12, 12> kkt;
  Eigen::PartialPivLU<Eigen::Matrix<double, 12, 12>> lu;
  explicit Work(const pin::Model &model)
      : data(model), j_tip(pin::Data::Matrix6x::Zero(6, model.nv)), j_corner(pin::Data::Matrix6x::Zero(6, model.nv)) {}
};

// The timed computation: RNEA on the tree, frame Jacobians of the six cut points, the 12 × 12
// solve. Returns the actuator torques.
Vector3d closed_loop_torques(const CutTree &t, Work &w, const TreeState &s) {
  const pin::Model &model = t.model;
  const Eigen::VectorXd &tau_tree = pin::rnea(model, w.data, s.q, s.v, s.a, s.fext);
  pin::computeJointJacobians(model, w.data, s.q);
  w.kkt.setZero();
  for (int i = 0; i < 3; ++i) {
    w.j_tip.setZero();
    w.j_corner.setZero();
    pin::getFrameJacobian(model, w.data, t.leg_tip[i], pin::LOCAL_WORLD_ALIGNED, w.j_tip);
    pin::getFrameJacobian(model, w.data, t.corner[i], pin::LOCAL_WORLD_ALIGNED, w.j_corner);
    w.kkt.block<12, 3>(0, 3 * i) = (w.j_tip.topRows<3>() - w.j_corner.topRows<3>()).transpose();
  }
  for (int i = 0; i < 3; ++i) w.kkt(t.theta_v[i], 9 + i) = 1.0;
  w.lu.compute(w.kkt);
  const Eigen::Matrix<double, 12, 1> x = w.lu.solve(Eigen::Matrix<double, 12, 1>(tau_tree));
  return x.tail<3>();
}

// The cut constraints at position, velocity and acceleration level (largest residual of each),
// and the handed ω against the Euler-rate formula of SPEC §3.3.
struct Residuals {
  double position = 0, velocity = 0, acceleration = 0, omega = 0;
};

Residuals residuals(const CutTree &t, Work &w, const TreeState &ts, const State &s) {
  const pin::Model &model = t.model;
  pin::forwardKinematics(model, w.data, ts.q, ts.v, ts.a);
  pin::updateFramePlacements(model, w.data);
  Residuals r;
  for (int i = 0; i < 3; ++i) {
    const auto rf = pin::LOCAL_WORLD_ALIGNED;
    r.position = std::max(r.position, (w.data.oMf[t.leg_tip[i]].translation() - w.data.oMf[t.corner[i]].translation()).norm());
    r.velocity = std::max(r.velocity, (pin::getFrameVelocity(model, w.data, t.leg_tip[i], rf).linear() -
                                       pin::getFrameVelocity(model, w.data, t.corner[i], rf).linear()).norm());
    r.acceleration = std::max(r.acceleration, (pin::getFrameClassicalAcceleration(model, w.data, t.leg_tip[i], rf).linear() -
                                               pin::getFrameClassicalAcceleration(model, w.data, t.corner[i], rf).linear()).norm());
  }
  const double px = s.q[9], py = s.q[10], dx = s.qd[9], dy = s.qd[10], dz = s.qd[11];
  const Vector3d omega(dx + std::sin(py) * dz, std::cos(px) * dy - std::sin(px) * std::cos(py) * dz,
                       std::sin(px) * dy + std::cos(px) * std::cos(py) * dz);
  r.omega = (omega - s.omega).norm();
  return r;
}

// Keeps the optimiser from dropping or hoisting the timed work.
template <typename T>
inline void keep(T const &value) {
  asm volatile("" : : "g"(&value) : "memory");
}

// Median seconds per call of f over `batches` batches of about `batch_seconds` each (the
// batch size calibrated on a warm-up run, as `rrs3 bench` does).
template <typename F>
double time_per_call(int batches, double batch_seconds, F f) {
  using clock = std::chrono::steady_clock;
  long n = 1;
  for (;;) {
    auto t0 = clock::now();
    for (long k = 0; k < n; ++k) f();
    double dt = std::chrono::duration<double>(clock::now() - t0).count();
    if (dt > batch_seconds / 4 || n > (1L << 30)) {
      n = std::max(1L, (long)std::ceil(n * batch_seconds / std::max(dt, 1e-9)));
      break;
    }
    n *= 4;
  }
  std::vector<double> per_call;
  for (int b = 0; b < std::max(batches, 1); ++b) {
    auto t0 = clock::now();
    for (long k = 0; k < n; ++k) f();
    per_call.push_back(std::chrono::duration<double>(clock::now() - t0).count() / n);
  }
  std::sort(per_call.begin(), per_call.end());
  return per_call[per_call.size() / 2];
}

}  // namespace

int main(int argc, char **argv) {
  std::string path;
  bool check_only = false;
  int batches = 21;
  double batch_seconds = 0.02;
  for (int k = 1; k < argc; ++k) {
    std::string a = argv[k];
    if (a == "--check") {
      check_only = true;
    } else if (a == "--batches" && k + 1 < argc) {
      batches = std::atoi(argv[++k]);
    } else if (a == "--batch-seconds" && k + 1 < argc) {
      batch_seconds = std::atof(argv[++k]);
    } else if (path.empty() && a[0] != '-') {
      path = a;
    } else {
      fail("usage: rrs3_pinocchio STATES.txt [--check] [--batches N] [--batch-seconds S]");
    }
  }
  if (path.empty()) fail("usage: rrs3_pinocchio STATES.txt [--check] [--batches N] [--batch-seconds S]");
  const std::vector<Mechanism> mechanisms = read_states(path);

  bool ok = true;
  double worst_rel = 0;
  int count = 0;
  for (const Mechanism &m : mechanisms) {
    const CutTree t = build(m);
    Work w(t.model);
    double rel_max = 0;
    Residuals res_max;
    for (const State &s : m.states) {
      const TreeState ts = tree_state(t, m, s);
      const Vector3d tau = closed_loop_torques(t, w, ts);
      const double rel = (tau - s.tau).cwiseAbs().maxCoeff() / s.tau.cwiseAbs().maxCoeff();
      const Residuals r = residuals(t, w, ts, s);
      const bool good = rel <= kTorqueTol && r.position <= kPositionTol && r.velocity <= kVelocityTol &&
                        r.acceleration <= kAccelerationTol && r.omega <= kOmegaTol;
      if (!good) {
        ok = false;
        std::printf("FAIL %s %s %s: tau pinocchio (%.15g, %.15g, %.15g) rrs3 (%.15g, %.15g, %.15g), relative difference %.3e; "
                    "cut residuals %.3e m, %.3e m/s, %.3e m/s2, omega %.3e rad/s\n",
                    m.name.c_str(), s.label.c_str(), s.mode.c_str(), tau[0], tau[1], tau[2], s.tau[0], s.tau[1], s.tau[2], rel,
                    r.position, r.velocity, r.acceleration, r.omega);
      }
      rel_max = std::max(rel_max, rel);
      res_max.position = std::max(res_max.position, r.position);
      res_max.velocity = std::max(res_max.velocity, r.velocity);
      res_max.acceleration = std::max(res_max.acceleration, r.acceleration);
      res_max.omega = std::max(res_max.omega, r.omega);
      if (&m == &mechanisms[0] && &s == &m.states[0])
        std::printf("%s %s (%s): tau = (%.10f, %.10f, %.10f) N m (rrs3 (%.10f, %.10f, %.10f))\n", m.name.c_str(), s.label.c_str(),
                    s.mode.c_str(), tau[0], tau[1], tau[2], s.tau[0], s.tau[1], s.tau[2]);
    }
    count += (int)m.states.size();
    worst_rel = std::max(worst_rel, rel_max);
    std::printf("%s (b %g m, p %g m): %zu states, tau max relative difference %.2e; cut residuals max %.1e m, %.1e m/s, %.1e m/s2; "
                "omega %.1e rad/s\n",
                m.name.c_str(), m.b, m.p, m.states.size(), rel_max, res_max.position, res_max.velocity, res_max.acceleration,
                res_max.omega);
  }
  std::printf("%s: %d states, Pinocchio %s against rrs3 virtual work, max relative difference %.2e (tolerance %.0e)\n",
              ok ? "ok" : "FAILED", count, PINOCCHIO_VERSION, worst_rel, kTorqueTol);
  if (!ok) return 1;
  if (check_only) {
    std::printf("{\"states\": %d, \"max_rel_diff\": %.3e}\n", count, worst_rel);
    return 0;
  }

  // Time the first state (the one `rrs3 bench` times), the whole call and its parts.
  const Mechanism &m = mechanisms[0];
  const CutTree t = build(m);
  Work w(t.model);
  const TreeState ts = tree_state(t, m, m.states[0]);
  const double total = time_per_call(batches, batch_seconds, [&] {
    keep(ts);
    Vector3d tau = closed_loop_torques(t, w, ts);
    keep(tau);
  });
  const double rnea = time_per_call(batches, batch_seconds, [&] {
    keep(ts);
    keep(pin::rnea(t.model, w.data, ts.q, ts.v, ts.a, ts.fext));
  });
  const double jac = time_per_call(batches, batch_seconds, [&] {
    keep(ts);
    pin::computeJointJacobians(t.model, w.data, ts.q);
    for (int i = 0; i < 3; ++i) {
      w.j_tip.setZero();
      w.j_corner.setZero();
      pin::getFrameJacobian(t.model, w.data, t.leg_tip[i], pin::LOCAL_WORLD_ALIGNED, w.j_tip);
      pin::getFrameJacobian(t.model, w.data, t.corner[i], pin::LOCAL_WORLD_ALIGNED, w.j_corner);
      keep(w.j_tip);
      keep(w.j_corner);
    }
  });
  closed_loop_torques(t, w, ts);
  const Eigen::Matrix<double, 12, 12> kkt = w.kkt;
  const Eigen::Matrix<double, 12, 1> rhs = w.data.tau;
  const double solve = time_per_call(batches, batch_seconds, [&] {
    keep(kkt);
    w.lu.compute(kkt);
    Eigen::Matrix<double, 12, 1> x = w.lu.solve(rhs);
    keep(x);
  });
  std::printf("median per call: %.0f ns (RNEA %.0f ns, joint + frame Jacobians %.0f ns, 12x12 LU solve %.0f ns)\n", total * 1e9,
              rnea * 1e9, jac * 1e9, solve * 1e9);
  std::printf("{\"states\": %d, \"max_rel_diff\": %.3e, \"pinocchio_id_ns\": %.1f, \"rnea_ns\": %.1f, \"jacobians_ns\": %.1f, "
              "\"solve_ns\": %.1f}\n",
              count, worst_rel, total * 1e9, rnea * 1e9, jac * 1e9, solve * 1e9);
  return 0;
}
