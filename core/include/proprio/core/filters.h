#pragma once
/// @file
/// Causal filters for the observer: a bank of second-order state-variable filters that low-pass
/// a vector signal and differentiate it in one go.

#include <Eigen/Core>

namespace proprio {

/// A bank of identical critically damped (by default) second-order low-pass filters, one per
/// channel, in state-variable form
///
///     y'' = omega^2 (u - y) - 2 zeta omega y',     omega = 2 pi cutoff,
///
/// discretized exactly for an input that runs linearly from one sample to the next (first-order
/// hold between the previous and the current sample, so still causal). Outputs per
/// channel: value() = y, the low-passed signal (DC gain 1), and derivative() = y', the low-passed
/// time derivative of u (transfer function s omega^2 / (s^2 + 2 zeta omega s + omega^2)). Both
/// outputs carry the same delay, at low frequency 2 zeta / omega behind the current sample (e.g.
/// 21.2 ms at 15 Hz, zeta = 1). A constant or constant-slope input is differentiated exactly once
/// the transient (a few 1 / omega) has passed, and its value lags by exactly that delay.
class DifferentiatorBank {
 public:
  DifferentiatorBank() = default;
  /// @throws std::invalid_argument for channels < 0, rate <= 0, cutoff <= 0 or >= rate / 2,
  ///   damping <= 0 (naming the value).
  DifferentiatorBank(int channels, double rate, double cutoff, double damping = 1.0);

  int channels() const { return static_cast<int>(y_.size()); }
  /// Starts every channel at rest at u0 (y = u0, y' = 0). @pre u0.size() == channels()
  /// (@throws std::invalid_argument otherwise).
  void reset(const Eigen::Ref<const Eigen::VectorXd>& u0);
  /// One sample. Cost: O(channels), no allocation. @pre u.size() == channels()
  /// (@throws std::invalid_argument otherwise).
  void update(const Eigen::Ref<const Eigen::VectorXd>& u);
  const Eigen::VectorXd& value() const { return y_; }
  const Eigen::VectorXd& derivative() const { return dy_; }
  /// Low-frequency delay of the outputs behind the current sample, 2 zeta / omega, s.
  double delay() const { return delay_; }

 private:
  Eigen::Matrix2d Ad_ = Eigen::Matrix2d::Identity();
  Eigen::Vector2d Bu_ = Eigen::Vector2d::Zero(), Bs_ = Eigen::Vector2d::Zero();
  Eigen::VectorXd y_, dy_, u_prev_;
  double delay_ = 0.0;
};

}  // namespace proprio
