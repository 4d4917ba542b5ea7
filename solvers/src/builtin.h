#pragma once
// Internal: factories of the built-in solvers (each in its own translation unit, where its
// library's headers stay).

#include <memory>

#include "proprio/multicontact/solver.h"

namespace proprio::solvers::detail {

std::unique_ptr<mc::Solver> makeIpoptSolver();
std::unique_ptr<mc::Solver> makeCeresSolver();

}  // namespace proprio::solvers::detail
