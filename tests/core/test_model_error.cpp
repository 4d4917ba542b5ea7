// Model error: perturbed mass properties for the observer, the plant stays exact.
#include <gtest/gtest.h>

#include "proprio/core/model_error.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

const RobotModel& ownModel() {
  static const RobotModel model = loadUrdf(test::ownModelUrdf());
  return model;
}

TEST(ModelError, ZeroPercentIsAnExactCopy) {
  const RobotModel out = perturbModel(ownModel(), 0.0, 3);
  for (size_t b = 0; b < out.bodies.size(); ++b) {
    EXPECT_EQ(out.bodies[b].inertia.mass, ownModel().bodies[b].inertia.mass);
    EXPECT_EQ(out.bodies[b].inertia.p_BBcm, ownModel().bodies[b].inertia.p_BBcm);
  }
}

TEST(ModelError, MassesAndCentresStayWithinThePercentage) {
  const double p = 10.0;
  const RobotModel out = perturbModel(ownModel(), p, 42);
  bool any_changed = false;
  for (size_t b = 0; b < out.bodies.size(); ++b) {
    const SpatialInertia& a = ownModel().bodies[b].inertia;
    const SpatialInertia& c = out.bodies[b].inertia;
    if (a.mass <= 0) {
      EXPECT_EQ(c.mass, 0.0);
      continue;
    }
    const double scale = c.mass / a.mass;
    EXPECT_LE(std::abs(scale - 1.0), p / 100 + 1e-12) << out.bodies[b].name;
    // Inertia scaled consistently with the mass.
    EXPECT_TRUE(c.I_BBcm_B.isApprox(scale * a.I_BBcm_B, 1e-12)) << out.bodies[b].name;
    const auto& v = ownModel().bodies[b].mesh_B.vertices;
    Eigen::Vector3d lo = v.front(), hi = v.front();
    for (const auto& x : v) {
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    EXPECT_LE((c.p_BBcm - a.p_BBcm).norm(), p / 100 * (hi - lo).norm() + 1e-12);
    any_changed = any_changed || scale != 1.0;
  }
  EXPECT_TRUE(any_changed);
  EXPECT_EQ(out.joints.size(), ownModel().joints.size());
}

TEST(ModelError, SeededAndReproducible) {
  const RobotModel a = perturbModel(ownModel(), 5.0, 1), b = perturbModel(ownModel(), 5.0, 1),
                   c = perturbModel(ownModel(), 5.0, 2);
  EXPECT_EQ(a.totalMass(), b.totalMass());
  EXPECT_NE(a.totalMass(), c.totalMass());
}

TEST(ModelError, RejectsBadPercentages) {
  try {
    perturbModel(ownModel(), -1.0, 1);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("percent"), std::string::npos);
  }
  EXPECT_THROW(perturbModel(ownModel(), 100.0, 1), std::invalid_argument);
}

}  // namespace
}  // namespace proprio
