// Finite-difference checks of analytic Jacobians, shared by the tests (STYLE.md: every analytic
// Jacobian is checked against finite differences).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

namespace legtrack::test {

// Central finite differences of f: R^n -> R^m at x, step h(i) for coordinate i; m x n.
inline Eigen::MatrixXd NumericJacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                       const Eigen::VectorXd& x, const Eigen::VectorXd& h) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (int i = 0; i < x.size(); ++i) {
    Eigen::VectorXd plus = x, minus = x;
    plus(i) += h(i);
    minus(i) -= h(i);
    J.col(i) = (f(plus) - f(minus)) / (2.0 * h(i));
  }
  return J;
}

// The project's acceptance rule: |analytic - numeric| <= tolerance * max(1, |analytic|) per entry, with
// tolerance 1e-6 unless a test states why its function needs another (a tighter one for closed forms,
// a looser one where the function itself is only accurate to a tolerance); `what` names the Jacobian
// in the failure message.
inline void ExpectJacobianNear(const Eigen::MatrixXd& analytic, const Eigen::MatrixXd& numeric, const std::string& what,
                               double tolerance = 1e-6) {
  ASSERT_EQ(analytic.rows(), numeric.rows()) << what;
  ASSERT_EQ(analytic.cols(), numeric.cols()) << what;
  for (int r = 0; r < analytic.rows(); ++r) {
    for (int c = 0; c < analytic.cols(); ++c) {
      EXPECT_LE(std::abs(analytic(r, c) - numeric(r, c)), tolerance * std::max(1.0, std::abs(analytic(r, c))))
          << what << " entry (" << r << ", " << c << "): analytic " << analytic(r, c) << ", numeric "
          << numeric(r, c);
    }
  }
}

}  // namespace legtrack::test
