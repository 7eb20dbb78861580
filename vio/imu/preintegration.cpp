#include "vio/imu/preintegration.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace palsim::vio {

namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Matrix15x6 = Eigen::Matrix<double, 15, 6>;
using Vector6 = Eigen::Matrix<double, 6, 1>;

bool finite(const Vector3d& v) { return v.allFinite(); }

void requireFiniteBias(const Vector3d& b_a, const Vector3d& b_g, const char* where) {
  if (!finite(b_a) || !finite(b_g)) {
    throw std::invalid_argument(std::string(where) + ": the biases must be finite");
  }
}

void requireFiniteSample(const Vector3d& acc, const Vector3d& gyr, const std::string& where) {
  if (!finite(acc) || !finite(gyr)) {
    throw std::invalid_argument(where + ": IMU sample is not finite");
  }
}

}  // namespace

// --- SO(3) ---------------------------------------------------------------------------------------

namespace so3 {

Matrix3d hat(const Vector3d& v) {
  Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Quaterniond exp(const Vector3d& phi) {
  const double theta_sq = phi.squaredNorm();
  // Below 1e-16 rad² the next Taylor terms (θ⁴/384, θ⁴/3840) are far below round-off.
  if (theta_sq < 1e-16) {
    const double s = 0.5 - theta_sq / 48;
    return Quaterniond(1 - theta_sq / 8, s * phi.x(), s * phi.y(), s * phi.z());
  }
  const double theta = std::sqrt(theta_sq);
  const double s = std::sin(0.5 * theta) / theta;
  return Quaterniond(std::cos(0.5 * theta), s * phi.x(), s * phi.y(), s * phi.z());
}

Vector3d log(const Quaterniond& q_in) {
  // The representative with w >= 0, so that the angle 2 atan2(|v|, w) is in [0, π].
  const Quaterniond q = q_in.w() < 0 ? Quaterniond(-q_in.w(), -q_in.x(), -q_in.y(), -q_in.z()) : q_in;
  const Vector3d v = q.vec();
  const double n_sq = v.squaredNorm();
  if (n_sq < 1e-16) return (2 / q.w()) * v;  // 2 atan2(n, w) / n = (2 / w)(1 - n²/3w² ...)
  const double n = std::sqrt(n_sq);
  return (2 * std::atan2(n, q.w()) / n) * v;
}

// Jr(φ) = I - a [φ]x + b [φ]x², a = (1 - cos θ)/θ² = 2 sin²(θ/2)/θ² (no cancellation),
// b = (θ - sin θ)/θ³. Taylor below 1e-3 rad: a = 1/2 - θ²/24, b = 1/6 - θ²/120 (next terms
// θ⁴/720, θ⁴/5040: below 1e-15).
Matrix3d rightJacobian(const Vector3d& phi) {
  const double theta_sq = phi.squaredNorm();
  double a, b;
  if (theta_sq < 1e-6) {
    a = 0.5 - theta_sq / 24;
    b = 1.0 / 6 - theta_sq / 120;
  } else {
    const double theta = std::sqrt(theta_sq);
    const double s = std::sin(0.5 * theta);
    a = 2 * s * s / theta_sq;
    b = (theta - std::sin(theta)) / (theta_sq * theta);
  }
  const Matrix3d K = hat(phi);
  return Matrix3d::Identity() - a * K + b * K * K;
}

// Jr⁻¹(φ) = I + ½ [φ]x + c [φ]x², c = 1/θ² - (1 + cos θ)/(2 θ sin θ). Taylor below 0.05 rad:
// c = 1/12 + θ²/720 + θ⁴/30240 (next term θ⁶/1209600 < 1.3e-14).
Matrix3d rightJacobianInverse(const Vector3d& phi) {
  const double theta_sq = phi.squaredNorm();
  double c;
  if (theta_sq < 0.0025) {
    c = 1.0 / 12 + theta_sq / 720 + theta_sq * theta_sq / 30240;
  } else {
    const double theta = std::sqrt(theta_sq);
    c = 1 / theta_sq - (1 + std::cos(theta)) / (2 * theta * std::sin(theta));
  }
  const Matrix3d K = hat(phi);
  return Matrix3d::Identity() + 0.5 * K + c * K * K;
}

}  // namespace so3

// --- ImuNoise ------------------------------------------------------------------------------------

void ImuNoise::validate() const {
  const struct {
    const char* name;
    double value;
    const char* unit;
  } fields[] = {{"acc_n", acc_n, "m/s^2/sqrt(Hz)"},
                {"gyr_n", gyr_n, "rad/s/sqrt(Hz)"},
                {"acc_w", acc_w, "m/s^3/sqrt(Hz)"},
                {"gyr_w", gyr_w, "rad/s^2/sqrt(Hz)"}};
  for (const auto& f : fields) {
    if (!std::isfinite(f.value) || f.value <= 0) {
      std::ostringstream os;
      os << "ImuNoise." << f.name << " must be finite and > 0 [" << f.unit << "], got " << f.value;
      throw std::invalid_argument(os.str());
    }
  }
}

std::string describe(const ImuNoise& noise) {
  std::ostringstream os;
  os.precision(17);
  os << "ImuNoise.acc_n: " << noise.acc_n << " m/s^2/sqrt(Hz)\n"
     << "ImuNoise.gyr_n: " << noise.gyr_n << " rad/s/sqrt(Hz)\n"
     << "ImuNoise.acc_w: " << noise.acc_w << " m/s^3/sqrt(Hz)\n"
     << "ImuNoise.gyr_w: " << noise.gyr_w << " rad/s^2/sqrt(Hz)\n";
  return os.str();
}

// --- Preintegration ------------------------------------------------------------------------------

Preintegration::Preintegration(const Vector3d& b_a, const Vector3d& b_g, const ImuNoise& noise)
    : noise_(noise), lin_ba_(b_a), lin_bg_(b_g) {
  noise_.validate();
  requireFiniteBias(b_a, b_g, "Preintegration");
}

void Preintegration::reset() {
  dt_s_ = 0;
  delta_q_ = Quaterniond::Identity();
  delta_v_.setZero();
  delta_p_.setZero();
  covariance_.setZero();
  jacobian_.setIdentity();
  cross_a_.setZero();
  cross_b_.setZero();
  var_a_.setZero();
  var_b_.setZero();
}

void Preintegration::integrate(double dt_s, const Vector3d& acc0, const Vector3d& gyr0, const Vector3d& acc1,
                               const Vector3d& gyr1) {
  if (!std::isfinite(dt_s) || dt_s <= 0) {
    throw std::invalid_argument("Preintegration::integrate: dt_s must be finite and > 0, got " +
                                std::to_string(dt_s));
  }
  requireFiniteSample(acc0, gyr0, "Preintegration::integrate (sample 0)");
  requireFiniteSample(acc1, gyr1, "Preintegration::integrate (sample 1)");
  Step s;
  s.dt_s = dt_s;
  s.raw_dt_s = dt_s;
  s.acc0 = acc0;
  s.gyr0 = gyr0;
  s.acc1 = acc1;
  s.gyr1 = gyr1;
  s.link = steps_.empty() ? Step::Link::kFresh : Step::Link::kShift;
  steps_.push_back(s);
  propagate(steps_.back());
}

bool Preintegration::integrate(const std::vector<ImuSample>& buffer, std::int64_t t0_ns, std::int64_t t1_ns) {
  if (t1_ns <= t0_ns) {
    throw std::invalid_argument("Preintegration::integrate: t1_ns (" + std::to_string(t1_ns) +
                                ") must be > t0_ns (" + std::to_string(t0_ns) + ")");
  }
  for (std::size_t k = 1; k < buffer.size(); ++k) {
    if (buffer[k].t_ns <= buffer[k - 1].t_ns) {
      throw std::invalid_argument(
          "Preintegration::integrate: buffer time stamps not strictly increasing at index " +
          std::to_string(k) + " (" + std::to_string(buffer[k - 1].t_ns) + " then " +
          std::to_string(buffer[k].t_ns) + " ns)");
    }
  }
  if (buffer.empty() || buffer.front().t_ns > t0_ns || buffer.back().t_ns < t1_ns) return false;

  // Last sample at or before t0 (exists: front <= t0), and it is not the last one (back >= t1 > t0).
  const auto after_t0 = std::upper_bound(buffer.begin(), buffer.end(), t0_ns,
                                         [](std::int64_t t, const ImuSample& s) { return t < s.t_ns; });
  std::size_t k = static_cast<std::size_t>(after_t0 - buffer.begin()) - 1;

  std::vector<Step> new_steps;
  for (; k + 1 < buffer.size() && buffer[k].t_ns < t1_ns; ++k) {
    const ImuSample& a = buffer[k];
    const ImuSample& b = buffer[k + 1];
    requireFiniteSample(a.acc, a.gyr, "Preintegration::integrate (buffer index " + std::to_string(k) + ")");
    requireFiniteSample(b.acc, b.gyr,
                        "Preintegration::integrate (buffer index " + std::to_string(k + 1) + ")");
    const std::int64_t s_ns = std::max(t0_ns, a.t_ns);
    const std::int64_t e_ns = std::min(t1_ns, b.t_ns);
    const double raw_ns = static_cast<double>(b.t_ns - a.t_ns);
    const double alpha = static_cast<double>(s_ns - a.t_ns) / raw_ns;  // 0 on a raw sample
    const double beta = static_cast<double>(e_ns - a.t_ns) / raw_ns;   // 1 on a raw sample
    Step s;
    s.dt_s = static_cast<double>(e_ns - s_ns) * 1e-9;
    s.raw_dt_s = raw_ns * 1e-9;
    // (1 - 0) x + 0 y = x and 0 x + 1 y = y exactly, so whole intervals use the raw samples as given.
    s.acc0 = (1 - alpha) * a.acc + alpha * b.acc;
    s.gyr0 = (1 - alpha) * a.gyr + alpha * b.gyr;
    s.acc1 = (1 - beta) * a.acc + beta * b.acc;
    s.gyr1 = (1 - beta) * a.gyr + beta * b.gyr;
    s.c0a = 1 - alpha;
    s.c0b = alpha;
    s.c1a = 1 - beta;
    s.c1b = beta;
    s.ta_ns = a.t_ns;
    s.tb_ns = b.t_ns;
    const Step* prev = !new_steps.empty() ? &new_steps.back() : (!steps_.empty() ? &steps_.back() : nullptr);
    if (prev == nullptr || prev->tb_ns == kNoTime) {
      s.link = Step::Link::kFresh;
    } else if (prev->ta_ns == s.ta_ns && prev->tb_ns == s.tb_ns) {
      s.link = Step::Link::kSame;
    } else if (prev->tb_ns == s.ta_ns) {
      s.link = Step::Link::kShift;
    } else {
      s.link = Step::Link::kFresh;
    }
    new_steps.push_back(s);
  }
  for (const Step& s : new_steps) {
    steps_.push_back(s);
    propagate(steps_.back());
  }
  return true;
}

void Preintegration::repropagate(const Vector3d& b_a, const Vector3d& b_g) {
  requireFiniteBias(b_a, b_g, "Preintegration::repropagate");
  lin_ba_ = b_a;
  lin_bg_ = b_g;
  reset();
  for (const Step& s : steps_) propagate(s);
}

// One midpoint step and its linearisation.
//
// Step (h = s.dt_s, R0 = ΔR_k, u = a_m - b_a, φ = (½(w_m0 + w_m1) - b_g) h):
//   R1 = R0 Exp(φ),  ā = ½ (R0 u0 + R1 u1),  Δv' = Δv + ā h,  Δp' = Δp + Δv h + ½ ā h² = Δp + ½ h (Δv + Δv').
//
// Linearisation. x = [δp δθ δv δb_a δb_g] is a perturbation of the computed state (rotation on the
// right, R -> R Exp(δθ); δb = a change of the bias used for compensation), ν0, ν1 additive
// perturbations [ν_acc; ν_gyr] of the two samples. A bias change δb acts like ν0 = ν1 = -δb.
//   rotation:  R0 Exp(δθ) Exp(φ + δφ) = R1 Exp(Exp(φ)ᵀ δθ + Jr(φ) δφ),  δφ = ½ h (ν_g0 + ν_g1)
//              => δθ' = Exp(φ)ᵀ δθ + ½ h Jr(φ) (ν_g0 + ν_g1)
//   velocity:  R0 u0 -> R0 (I + [δθ]x)(u0 + ν_a0) ≈ R0 u0 - R0 [u0]x δθ + R0 ν_a0, likewise R1 u1 with δθ'
//              => δv' = δv - ½ h (R0 [u0]x δθ + R1 [u1]x δθ') + ½ h (R0 ν_a0 + R1 ν_a1)
//   position:  δp' = δp + ½ h (δv + δv')  (the rule is linear in Δv)
// Collecting terms, x' = F x + G0 ν0 + G1 ν1 with
//   F_θθ = Exp(φ)ᵀ                         F_θbg = -h Jr
//   F_vθ = -½ h (R0 [u0]x + R1 [u1]x Exp(φ)ᵀ)   F_vba = -½ h (R0 + R1)   F_vbg = ½ h² R1 [u1]x Jr
//   F_pp = I, F_pv = h I, F_p* = ½ h F_v* (θ, b_a, b_g)   F_vv = F_bb = I
//   G0: θ <- ν_g0: ½ h Jr;  v <- ν_a0: ½ h R0;  v <- ν_g0: -¼ h² R1 [u1]x Jr;  p <- ½ h (v rows)
//   G1: θ <- ν_g1: ½ h Jr;  v <- ν_a1: ½ h R1;  v <- ν_g1: -¼ h² R1 [u1]x Jr;  p <- ½ h (v rows)
// (the bias columns of F are -(G0 + G1)). This is the exact derivative of the discrete step (exact
// Exp and Jr, not VINS' I - [w]x h and ½ h I), so J = Π F is the exact bias Jacobian of the
// computed deltas.
//
// Noise. The error of the estimate is x with δb = e_b = b_lin - b_true and ν = n - e_b, n the white
// noise of the sample. The samples are raw samples or interpolations between two raw samples a, b:
// ν0 = c0a n_a + c0b n_b, ν1 = c1a n_a + c1b n_b (minus e_b), so the step adds M_a n_a + M_b n_b with
// M_a = c0a G0 + c1a G1, M_b = c0b G0 + c1b G1. A raw sample's noise enters two steps (or more, at
// interpolated ends), so x is correlated with it: X_r = E[x n_rᵀ] is carried for the raw pair of the
// last step and
//   P' = F P Fᵀ + Σ_r (M_r Σ_r M_rᵀ + F X_r M_rᵀ + M_r X_rᵀ Fᵀ) + Gw Σw Gwᵀ,   X_r' = F X_r + M_r Σ_r
// where X_r is the carried one if raw sample r appeared before (kShift: the new a is the old b;
// kSame: both), else 0; Σ_r = diag(acc_n² , gyr_n²)/Δt_raw (Kalibr: white noise of density σ
// sampled every Δt has variance σ²/Δt). Bias walk over the step, w ~ N(0, diag(acc_w², gyr_w²) h):
// e_b' = e_b - w, and the end sample sees ν1 = n1 - e_b' = n1 - e_b + w, so Gw = [G1 (rows p θ v);
// -I (bias rows)].
namespace {

// The non-trivial blocks of one step's F (every other block is 0, F_pp = F_vv = F_bb = I, F_pv = h I).
// F is applied blockwise: 9 products of 3x3 blocks per column instead of 15 dense rows (the step
// costs about a third of a dense F P Fᵀ).
struct StepTransition {
  double h;
  Matrix3d p_th, p_ba, p_bg, th_th, th_bg, v_th, v_ba, v_bg;

  template <int N>
  Eigen::Matrix<double, 15, N> apply(const Eigen::Matrix<double, 15, N>& B) const {
    using Pi = Preintegration;
    Eigen::Matrix<double, 15, N> A;
    const auto B_p = B.template middleRows<3>(Pi::kP);
    const auto B_th = B.template middleRows<3>(Pi::kR);
    const auto B_v = B.template middleRows<3>(Pi::kV);
    const auto B_ba = B.template middleRows<3>(Pi::kBa);
    const auto B_bg = B.template middleRows<3>(Pi::kBg);
    A.template middleRows<3>(Pi::kP) = B_p + h * B_v + p_th * B_th + p_ba * B_ba + p_bg * B_bg;
    A.template middleRows<3>(Pi::kR) = th_th * B_th + th_bg * B_bg;
    A.template middleRows<3>(Pi::kV) = B_v + v_th * B_th + v_ba * B_ba + v_bg * B_bg;
    A.template bottomRows<6>() = B.template bottomRows<6>();
    return A;
  }
};

}  // namespace

void Preintegration::propagate(const Step& s) {
  const double h = s.dt_s;
  const Matrix3d R0 = delta_q_.toRotationMatrix();
  const Vector3d u0 = s.acc0 - lin_ba_;
  const Vector3d u1 = s.acc1 - lin_ba_;
  const Vector3d phi = (0.5 * (s.gyr0 + s.gyr1) - lin_bg_) * h;
  const Quaterniond q_step = so3::exp(phi);
  const Quaterniond q1 = (delta_q_ * q_step).normalized();
  const Matrix3d R1 = q1.toRotationMatrix();
  const Vector3d a_mid = 0.5 * (R0 * u0 + R1 * u1);
  delta_p_ += delta_v_ * h + 0.5 * h * h * a_mid;
  delta_v_ += a_mid * h;
  delta_q_ = q1;
  dt_s_ += h;

  const Matrix3d step_T = q_step.toRotationMatrix().transpose();
  const Matrix3d Jr = so3::rightJacobian(phi);
  const Matrix3d R1_u1x = R1 * so3::hat(u1);

  StepTransition F;
  F.h = h;
  F.th_th = step_T;
  F.th_bg = -h * Jr;
  F.v_th = -0.5 * h * (R0 * so3::hat(u0) + R1_u1x * step_T);
  F.v_ba = -0.5 * h * (R0 + R1);
  F.v_bg = 0.5 * h * h * R1_u1x * Jr;
  F.p_th = 0.5 * h * F.v_th;
  F.p_ba = 0.5 * h * F.v_ba;
  F.p_bg = 0.5 * h * F.v_bg;

  // G0, G1 (rows p θ v; their bias rows are zero), columns [acc (0..2), gyr (3..5)] of one sample.
  using Matrix9x6 = Eigen::Matrix<double, 9, 6>;
  Matrix9x6 G0 = Matrix9x6::Zero(), G1 = Matrix9x6::Zero();
  const Matrix3d G_th_g = 0.5 * h * Jr;
  const Matrix3d G_v_g = -0.25 * h * h * R1_u1x * Jr;
  G0.block<3, 3>(kR, 3) = G_th_g;
  G0.block<3, 3>(kV, 0) = 0.5 * h * R0;
  G0.block<3, 3>(kV, 3) = G_v_g;
  G1.block<3, 3>(kR, 3) = G_th_g;
  G1.block<3, 3>(kV, 0) = 0.5 * h * R1;
  G1.block<3, 3>(kV, 3) = G_v_g;
  G0.middleRows<3>(kP) = 0.5 * h * G0.middleRows<3>(kV);
  G1.middleRows<3>(kP) = 0.5 * h * G1.middleRows<3>(kV);
  const Matrix9x6 M_a = s.c0a * G0 + s.c1a * G1;
  const Matrix9x6 M_b = s.c0b * G0 + s.c1b * G1;

  // Raw samples a, b of this step: their noise variances and the carried cross-covariances.
  Vector6 fresh;
  fresh << Eigen::Vector3d::Constant(noise_.acc_n * noise_.acc_n / s.raw_dt_s),
      Eigen::Vector3d::Constant(noise_.gyr_n * noise_.gyr_n / s.raw_dt_s);
  Vector6 var_a = fresh, var_b = fresh;
  const bool a_seen = s.link != Step::Link::kFresh;  // raw sample a appeared in the previous step
  const bool b_seen = s.link == Step::Link::kSame;
  const Matrix15x6 FX_a =
      a_seen ? F.apply<6>(s.link == Step::Link::kShift ? cross_b_ : cross_a_) : Matrix15x6::Zero().eval();
  const Matrix15x6 FX_b = b_seen ? F.apply<6>(cross_b_) : Matrix15x6::Zero().eval();
  if (a_seen) var_a = s.link == Step::Link::kShift ? var_b_ : var_a_;
  if (b_seen) var_b = var_b_;

  Vector6 var_w;
  var_w << Eigen::Vector3d::Constant(noise_.acc_w * noise_.acc_w * h),
      Eigen::Vector3d::Constant(noise_.gyr_w * noise_.gyr_w * h);

  // F P Fᵀ = F (F P)ᵀ (P symmetric).
  const Matrix15 FP = F.apply<15>(covariance_);
  Matrix15 P = F.apply<15>(Matrix15(FP.transpose()));
  const Matrix9x6 MS_a = M_a * var_a.asDiagonal();
  const Matrix9x6 MS_b = M_b * var_b.asDiagonal();
  const Matrix9x6 G1S_w = G1 * var_w.asDiagonal();
  P.topLeftCorner<9, 9>().noalias() +=
      MS_a * M_a.transpose() + MS_b * M_b.transpose() + G1S_w * G1.transpose();
  // Bias walk: Gw = [G1; -I].
  P.block<9, 6>(0, 9) -= G1S_w;
  P.block<6, 9>(9, 0) -= G1S_w.transpose();
  P.bottomRightCorner<6, 6>() += var_w.asDiagonal();
  if (a_seen || b_seen) {
    Eigen::Matrix<double, 15, 9> cross = Eigen::Matrix<double, 15, 9>::Zero();
    if (a_seen) cross.noalias() += FX_a * M_a.transpose();
    if (b_seen) cross.noalias() += FX_b * M_b.transpose();
    P.leftCols<9>() += cross;
    P.topRows<9>() += cross.transpose();
  }
  covariance_ = 0.5 * (P + P.transpose());
  cross_a_ = FX_a;
  cross_a_.topRows<9>() += MS_a;
  cross_b_ = FX_b;
  cross_b_.topRows<9>() += MS_b;
  var_a_ = var_a;
  var_b_ = var_b;
  jacobian_ = F.apply<15>(jacobian_);
}

// --- Deltas and residual -------------------------------------------------------------------------

Quaterniond Preintegration::deltaQ(const Vector3d& b_g) const {
  return (delta_q_ * so3::exp(J_R_bg() * (b_g - lin_bg_))).normalized();
}

Vector3d Preintegration::deltaV(const Vector3d& b_a, const Vector3d& b_g) const {
  return delta_v_ + J_v_ba() * (b_a - lin_ba_) + J_v_bg() * (b_g - lin_bg_);
}

Vector3d Preintegration::deltaP(const Vector3d& b_a, const Vector3d& b_g) const {
  return delta_p_ + J_p_ba() * (b_a - lin_ba_) + J_p_bg() * (b_g - lin_bg_);
}

Preintegration::Vector15 Preintegration::residual(const Vector3d& p_i, const Quaterniond& q_i,
                                                  const Vector3d& v_i, const Vector3d& ba_i,
                                                  const Vector3d& bg_i, const Vector3d& p_j,
                                                  const Quaterniond& q_j, const Vector3d& v_j,
                                                  const Vector3d& ba_j, const Vector3d& bg_j,
                                                  const Vector3d& g_w) const {
  const double T = dt_s_;
  const Quaterniond qi = q_i.normalized();
  const Quaterniond qj = q_j.normalized();
  const Quaterniond qi_inv = qi.conjugate();
  Vector15 r;
  r.segment<3>(kP) = qi_inv * (p_j - p_i - v_i * T - 0.5 * T * T * g_w) - deltaP(ba_i, bg_i);
  r.segment<3>(kR) = so3::log(deltaQ(bg_i).conjugate() * qi_inv * qj);
  r.segment<3>(kV) = qi_inv * (v_j - v_i - g_w * T) - deltaV(ba_i, bg_i);
  r.segment<3>(kBa) = ba_j - ba_i;
  r.segment<3>(kBg) = bg_j - bg_i;
  return r;
}

bool Preintegration::sqrtInformation(Matrix15* W) const {
  if (steps_.size() < 2) return false;
  const Eigen::LLT<Matrix15> llt(covariance_);
  if (llt.info() != Eigen::Success) return false;
  const Matrix15 L = llt.matrixL();
  for (int k = 0; k < 15; ++k) {
    // L_kk² is the variance of component k left after conditioning on components 0..k-1.
    if (!(L(k, k) * L(k, k) >= 1e-12 * covariance_(k, k))) return false;
  }
  *W = llt.matrixL().solve(Matrix15::Identity());
  return true;
}

bool Preintegration::needsRepropagation(const Vector3d& /*b_a*/, const Vector3d& b_g,
                                        double threshold_rad) const {
  return (J_R_bg() * (b_g - lin_bg_)).norm() > threshold_rad;
}

}  // namespace palsim::vio
