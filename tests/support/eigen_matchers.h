// GoogleTest matchers for Eigen objects with readable failure messages (COLMAP's EigenMatrixNear).
#pragma once

#include <gmock/gmock.h>

#include <Eigen/Core>
#include <sstream>

namespace ptzcal::testing {

// EXPECT_THAT(a, EigenNear(b, 1e-12)): max |a - b| <= tol, element-wise, same shape.
MATCHER_P2(EigenNear, expected, tol, "") {
  if (arg.rows() != expected.rows() || arg.cols() != expected.cols()) {
    *result_listener << "shape " << arg.rows() << "x" << arg.cols() << " vs " << expected.rows()
                     << "x" << expected.cols();
    return false;
  }
  const double err = (arg - expected).cwiseAbs().maxCoeff();
  if (err > tol) {
    std::ostringstream os;
    os << "max abs difference " << err << " > " << tol << "\nactual:\n"
       << arg << "\nexpected:\n"
       << expected;
    *result_listener << os.str();
    return false;
  }
  return true;
}

}  // namespace ptzcal::testing
