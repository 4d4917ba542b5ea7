#include "proprio/core/filters.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace proprio {

namespace {

// exp(M) by scaling and squaring with a Taylor series (4 x 4, set-up only).
Eigen::Matrix4d expm(const Eigen::Matrix4d& M) {
  const double norm = M.cwiseAbs().rowwise().sum().maxCoeff();
  int squarings = 0;
  while (norm / std::pow(2.0, squarings) > 0.5) ++squarings;
  const Eigen::Matrix4d A = M / std::pow(2.0, squarings);
  Eigen::Matrix4d E = Eigen::Matrix4d::Identity(), term = Eigen::Matrix4d::Identity();
  for (int k = 1; k <= 20; ++k) {
    term = term * A / k;
    E += term;
  }
  for (int i = 0; i < squarings; ++i) E = E * E;
  return E;
}

}  // namespace

DifferentiatorBank::DifferentiatorBank(int channels, double rate, double cutoff, double damping) {
  if (channels < 0)
    throw std::invalid_argument("DifferentiatorBank: expected channels >= 0, got " +
                                std::to_string(channels));
  if (!(rate > 0.0))
    throw std::invalid_argument("DifferentiatorBank: expected rate > 0 Hz, got " +
                                std::to_string(rate));
  if (!(cutoff > 0.0) || !(cutoff < 0.5 * rate))
    throw std::invalid_argument("DifferentiatorBank: expected 0 < cutoff < rate / 2 = " +
                                std::to_string(0.5 * rate) + " Hz, got " + std::to_string(cutoff));
  if (!(damping > 0.0))
    throw std::invalid_argument("DifferentiatorBank: expected damping > 0, got " +
                                std::to_string(damping));
  const double w = 2.0 * M_PI * cutoff, T = 1.0 / rate;
  // Augmented state [y, y', u, du/dt] with du/dt constant over the period (first-order hold).
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  M(0, 1) = 1.0;
  M(1, 0) = -w * w;
  M(1, 1) = -2.0 * damping * w;
  M(1, 2) = w * w;
  M(2, 3) = 1.0;
  const Eigen::Matrix4d E = expm(M * T);
  Ad_ = E.topLeftCorner<2, 2>();
  Bu_ = E.block<2, 1>(0, 2);
  Bs_ = E.block<2, 1>(0, 3) * rate;
  delay_ = 2.0 * damping / w;
  y_ = Eigen::VectorXd::Zero(channels);
  dy_ = Eigen::VectorXd::Zero(channels);
  u_prev_ = Eigen::VectorXd::Zero(channels);
}

void DifferentiatorBank::reset(const Eigen::Ref<const Eigen::VectorXd>& u0) {
  if (u0.size() != y_.size())
    throw std::invalid_argument("DifferentiatorBank::reset: expected " + std::to_string(y_.size()) +
                                " channels, got " + std::to_string(u0.size()));
  y_ = u0;
  u_prev_ = u0;
  dy_.setZero();
}

void DifferentiatorBank::update(const Eigen::Ref<const Eigen::VectorXd>& u) {
  if (u.size() != y_.size())
    throw std::invalid_argument("DifferentiatorBank::update: expected " +
                                std::to_string(y_.size()) + " channels, got " +
                                std::to_string(u.size()));
  const double a00 = Ad_(0, 0), a01 = Ad_(0, 1), a10 = Ad_(1, 0), a11 = Ad_(1, 1);
  const double bu0 = Bu_(0), bu1 = Bu_(1), bs0 = Bs_(0), bs1 = Bs_(1);
  for (Eigen::Index i = 0; i < y_.size(); ++i) {
    const double y = y_[i], dy = dy_[i], u0 = u_prev_[i], du = u[i] - u0;
    y_[i] = a00 * y + a01 * dy + bu0 * u0 + bs0 * du;
    dy_[i] = a10 * y + a11 * dy + bu1 * u0 + bs1 * du;
    u_prev_[i] = u[i];
  }
}

}  // namespace proprio
