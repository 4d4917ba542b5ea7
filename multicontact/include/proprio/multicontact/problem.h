#pragma once
/// @file
/// The wrench-distribution problem of method.md section 6 as plain data with its exact
/// derivatives. (Contract placeholder: the multi-contact work fills in the data and derivatives.)

#include <Eigen/Core>

namespace proprio::mc {

class DistributionProblem {
 public:
  /// Number of unknowns of the solver's parameterization.
  int numVariables() const { return num_variables_; }

 private:
  int num_variables_ = 0;
};

}  // namespace proprio::mc
