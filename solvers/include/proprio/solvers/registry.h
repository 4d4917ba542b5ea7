#pragma once
/// @file
/// Solvers by name. The built-in ones ("ipopt", "ceres") are registered by the proprio::solvers
/// library; a researcher's solver registers with one call (see
/// notebooks_cpp/03_adding_a_solver.cpp) and is then selectable from a scenario
/// (`multicontact.solver: NAME`).

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "proprio/multicontact/solver.h"

namespace proprio::solvers {

using SolverFactory = std::function<std::unique_ptr<mc::Solver>()>;

/// Registers a solver under `name` (thread-safe; the built-ins are registered on the registry's
/// first use, so a static library cannot drop them). Set-up time only: allocates.
/// @throws std::invalid_argument when the name is empty or taken (the built-ins included), or the
///   factory is empty.
void registerSolver(const std::string& name, SolverFactory factory);
/// Every registered name, sorted (the built-ins "ceres" and "ipopt" always among them).
std::vector<std::string> registeredSolvers();
/// A new solver from the factory registered under `name`; call its setup() before solve().
/// @throws std::invalid_argument naming the unknown solver and listing the registered ones
///   ("unknown solver 'x'; registered solvers: ceres, ipopt"), or when the factory returns null.
std::unique_ptr<mc::Solver> makeSolver(const std::string& name);

}  // namespace proprio::solvers
