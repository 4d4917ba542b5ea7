#include "proprio/solvers/registry.h"

#include <map>
#include <mutex>
#include <stdexcept>

#include "builtin.h"

namespace proprio::solvers {

namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, SolverFactory> factories;
};

Registry& registry() {
  static Registry r;
  return r;
}

void addLocked(Registry& r, const std::string& name, SolverFactory factory) {
  if (name.empty()) throw std::invalid_argument("registerSolver: empty solver name");
  if (!factory) throw std::invalid_argument("registerSolver: null factory for '" + name + "'");
  if (!r.factories.emplace(name, std::move(factory)).second)
    throw std::invalid_argument("registerSolver: a solver named '" + name +
                                "' is already registered");
}

// The built-in solvers, registered on first use of the registry (not by static initializers in
// their own translation units, which a static link could drop).
void ensureBuiltins(Registry& r) {
  static const bool done = [&r] {
    addLocked(r, "ceres", [] { return detail::makeCeresSolver(); });
    addLocked(r, "ipopt", [] { return detail::makeIpoptSolver(); });
    return true;
  }();
  (void)done;
}

std::string joined(const Registry& r) {
  std::string out;
  for (const auto& [name, factory] : r.factories) out += (out.empty() ? "" : ", ") + name;
  return out;
}

}  // namespace

void registerSolver(const std::string& name, SolverFactory factory) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  ensureBuiltins(r);
  addLocked(r, name, std::move(factory));
}

std::vector<std::string> registeredSolvers() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  ensureBuiltins(r);
  std::vector<std::string> names;
  for (const auto& [name, factory] : r.factories) names.push_back(name);
  return names;
}

std::unique_ptr<mc::Solver> makeSolver(const std::string& name) {
  Registry& r = registry();
  SolverFactory factory;
  {
    std::lock_guard<std::mutex> lock(r.mutex);
    ensureBuiltins(r);
    auto it = r.factories.find(name);
    if (it == r.factories.end())
      throw std::invalid_argument("unknown solver '" + name +
                                  "'; registered solvers: " + joined(r));
    factory = it->second;
  }
  std::unique_ptr<mc::Solver> solver = factory();
  if (!solver) throw std::invalid_argument("solver factory '" + name + "' returned null");
  return solver;
}

}  // namespace proprio::solvers
