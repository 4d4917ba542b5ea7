// The plant's time stepping: Simbody's integrators behind one small interface, and a driver of
// SimTK::CPodes (implicit BDF, Newton iterations, dense LAPACK) that does what Simbody 3.7's
// CPodesIntegrator does but takes the Newton matrix's Jacobian from the caller instead of one
// finite-difference evaluation of the dynamics per state variable. Internal to the Simbody
// adapter (includes Simbody headers; never compiled with NDEBUG).
#pragma once

#include <Simbody.h>

#include <functional>
#include <memory>
#include <vector>

#include "proprio/core/plant.h"

namespace proprio::detail {

/// What Plant::Impl needs from an integrator.
class PlantIntegrator {
 public:
  virtual ~PlantIntegrator() = default;
  /// Starts at s (realized or not); the first step has order 1.
  virtual void initialize(const SimTK::State& s) = 0;
  /// Restarts at the advanced state after a discontinuity (order 1, a new Jacobian).
  virtual void reinitialize() = 0;
  /// Advances toward t, never past it: to t, or by one internal step when constructed to return
  /// every internal step. Throws on failure.
  virtual void stepTo(double t) = 0;
  virtual const SimTK::State& getState() const = 0;
  virtual SimTK::State& updAdvancedState() = 0;
  double getTime() const { return getState().getTime(); }
  /// Totals since initialize().
  virtual PlantIntegratorStats totals() const = 0;
};

/// Simbody's own integrators (`kind` any of PlantConfig::Integrator; kCPodes is Simbody's
/// CPodesIntegrator with its finite-difference Jacobian).
std::unique_ptr<PlantIntegrator> makeSimbodyIntegrator(const SimTK::MultibodySystem& system,
                                                       PlantConfig::Integrator kind,
                                                       double accuracy, double max_step,
                                                       bool every_step);

/// The Jacobian d(ydot)/dy at the state s (realized through Velocity; y = q, u, z), column-major
/// with leading dimension ld, all n x n entries written.
using PlantJacobian = std::function<void(const SimTK::State& s, double* J, int ld, int n)>;

/// SimTK::CPodes driven as CPodesIntegrator drives it (BDF, Newton with convergence coefficient
/// 0.01, scalar tolerances `accuracy` relative and accuracy / 10 absolute, Simbody's local
/// projection onto the constraints, a stop time at every report so no step ends past it), with
/// `jacobian` for the Newton matrix (empty: CPodes' finite differences, as CPodesIntegrator).
/// `quaternions`: the first q index of each quaternion in the state; when they are the system's
/// only constraints, the projection normalizes them without realizing the kinematics. The system
/// must have no event triggers.
/// `halve`: the largest step is max_step while one step spans a report interval and half of it
/// while the error control takes shorter steps (so they tile the interval), retried whole every
/// 20 intervals (PlantConfig::max_step).
std::unique_ptr<PlantIntegrator> makeCPodesDriver(const SimTK::MultibodySystem& system,
                                                  double accuracy, double max_step, bool halve,
                                                  bool every_step, PlantJacobian jacobian,
                                                  std::vector<int> quaternions);

}  // namespace proprio::detail
