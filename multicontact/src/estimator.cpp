#include "proprio/multicontact/estimator.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "branch.h"
#include "proprio/core/mesh_query.h"
#include "proprio/multicontact/problem.h"

namespace proprio::mc {

const char* toString(MultiStatus status) {
  switch (status) {
    case MultiStatus::kNoContact:
      return "no_contact";
    case MultiStatus::kSolved:
      return "solved";
    case MultiStatus::kFallback:
      return "fallback";
    case MultiStatus::kNotIdentifiable:
      return "not_identifiable";
    case MultiStatus::kInputRejected:
      return "input_rejected";
    case MultiStatus::kHeld:
      return "held";
  }
  return "unknown";
}

namespace {

constexpr int kMaxCrossings = 256;
constexpr int kMaxWrench = 6 * kMaxContacts;
// A new contact matches a contact that ended on the previous sample when it is on the same body
// within this distance (it keeps that contact's id).
constexpr double kRematchDistance = 0.05;
// A contact that comes back where a reported contact was just pruned (the candidate kept from
// that pruning, Impl::weak) is reported only once it has been solved above the detection
// threshold on this many consecutive samples (or ObserverConfig::debounce, when longer): a
// hysteresis. While a contact's true force falls through the threshold its estimate straddles
// it: the contacts left after the pruning absorb part of its wrench, and what they cannot explain
// regrows it for a sample or two (measured on the own robot, noise-free: runs of one or two
// samples at 7-14 N against a 5.9 N threshold, the true force 1.3-3.4 N).
constexpr int kReturnDebounce = 3;
// The warm-started contacts are solved again from the linear split when their weighted leftover
// (joint torque in units of the joint thresholds) is above this and exceeds the thresholds
// (measured on the own robot, noise-free, three contacts: a warm start that carried a wrong basin
// left 5.4-11, a right one 0.04-0.9 at rest and up to 4 in the ramps' transients).
constexpr double kRestartLeftover = 3.0;

using Clock = std::chrono::steady_clock;
using MatW = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxWrench, kMaxWrench>;
using VecW = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWrench, 1>;

[[noreturn]] void fail(const std::string& what) {
  throw std::invalid_argument("MultiContactEstimator: " + what);
}

ForceDirection toProblem(MultiContactConfig::Direction d) {
  switch (d) {
    case MultiContactConfig::Direction::kPush:
      return ForceDirection::kPush;
    case MultiContactConfig::Direction::kPull:
      return ForceDirection::kPull;
    case MultiContactConfig::Direction::kEither:
      break;
  }
  return ForceDirection::kEither;
}

// A contact carried from one sample to the next.
struct Track {
  int body = -1;
  int id = -1;
  Eigen::Vector3d p_B = Eigen::Vector3d::Zero();   // point, body frame
  Eigen::Vector3d n_B = Eigen::Vector3d::UnitZ();  // outward normal there, body frame
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();
  bool solved = false;  // from a solver's solution (else a fallback guess: not a warm start)
  // Consecutive samples it was solved above the detection threshold, this one included. A new
  // contact is reported (and gets an id) from its ObserverConfig::debounce-th sample on.
  int age = 0;
  // It continues a reported contact that was pruned (kReturnDebounce), through the weak
  // candidates kept since and the unreported contacts they regrew.
  bool returning = false;
};

// What the estimator knows about problem slot k beyond the problem's own data.
struct SlotInfo {
  int id = -1;         // -1: new this sample
  bool fresh = false;  // its guess comes from the linear split (not a previous solution)
  // The leftover is a wrench on this contact's body that its point force cannot explain: a
  // second contact on the same link (reported not identifiable, with the summed wrench).
  bool shared = false;
  // New on a leaf below the contact with this id (kept beside it): its id when that one is gone.
  int heir_of = -1;
  int age = 0;             // its track's (Track::age), 0 when new this sample
  bool returning = false;  // Track::returning
  // The guess (the fallback when the solver fails), in W.
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();
};

}  // namespace

struct MultiContactEstimator::Impl {
  const Observer& obs;
  MultiContactConfig cfg;
  std::unique_ptr<Solver> solver;
  const RobotModel& robot;
  int nv = 0;
  double threshold = 0.0;
  BodySurfaces surfaces;
  detail::BranchAnalysis branch;
  DistributionProblem prob;
  int setup_contacts = -1;  // the shape the solver was last set up for

  // Row weights (from the observer's thresholds), the joint thresholds of this sample (the
  // observer's grown by the gain error's share, MultiContactConfig::torque_gain_error) and the
  // observer's own.
  Eigen::VectorXd weights, thresholds, base_thresholds, base_weights;
  // The joint coordinates whose rows this sample leaves out (a saturated torque reading): weight
  // 0, threshold infinite; back to their own on the next sample.
  std::vector<int> untrusted;
  int num_untrusted = 0;
  std::vector<Eigen::VectorXd> x_by_k;  // the unknowns for K contacts, size 5 K (no resizing)
  std::vector<SlotInfo> info;
  std::vector<Track> tracks, previous;
  int num_tracks = 0, num_previous = 0, next_id = 0;
  // Contacts pruned this sample (solved under the detection threshold) and on the previous one:
  // not reported, but the warm start of a leaf that covers them on the next sample, so a contact
  // that is arriving or leaving stays in its own solution's basin. (Started afresh from what the
  // reported contacts leave, which have absorbed its wrench, the solver can settle in another
  // local minimum: the weak contact well above the threshold, its neighbours off by as much.)
  std::vector<Track> weak, weak_previous;
  int num_weak = 0, num_weak_previous = 0;
  std::vector<int> leaf_bodies;
  std::vector<LineCrossing> crossings;
  std::vector<int> ranks;
  bool ranks_current = false;  // ranks are those of the current slots and unknowns
  std::vector<int> group;      // report(): the first slot of each slot's non-identifiable group

  // Scratch.
  Eigen::MatrixXd Bw;  // nv x 6 max: W J_k^T per contact
  MatW N;
  VecW rhs, wrench;
  Eigen::LDLT<MatW> ldlt;
  Eigen::VectorXd target, weighted, r;  // nv, nv, nv + 3 max
  Eigen::Matrix<double, 6, Eigen::Dynamic> J;

  // The slots, their information and unknowns, kept aside (preallocated: saving and loading
  // do not allocate).
  struct Saved {
    std::vector<ContactSlot> slots;
    std::vector<SlotInfo> info;
    Eigen::VectorXd x;
    int contacts = 0;
    bool solved = false;
    double leftover = 0.0;
  };
  Saved kept;              // before a growth (snapshot(), restore())
  Saved trial;             // the best removal so far (dropDependent())
  ContactSlot moved_slot;  // moveUp()'s copy of the slot it moves

  MultiEstimate out;

  Impl(const Observer& o, const MultiContactConfig& c, std::unique_ptr<Solver> s);

  int numContacts() const { return prob.numContacts(); }
  Eigen::VectorXd& x() { return x_by_k[prob.numContacts()]; }

  // Adds a slot on `body` (kinematics from the observer). Returns its index or -1 when full.
  int addSlot(int body, int id);
  // The joint thresholds and row weights of this sample (MultiContactConfig::torque_gain_error,
  // the rows of saturated torque readings left out).
  void setSampleThresholds();
  void setBody(int k, int body);
  void removeSlot(int k);
  void encodeGuess(int k);
  // The weighted least-squares split of `target` over the wrenches [n; f] at the bodies' origins
  // of slots [first, K): into `wrench` (6 per slot).
  void splitWrenches(int first, const Eigen::VectorXd& target_tau);
  // Slot k's guess from the wrench w = [n; f] at its body's origin: the line of action crossed
  // with the body's surface (or a successor's, which then becomes the slot's body). False when
  // the wrench has no force to speak of.
  bool guessFromWrench(int k, const Eigen::Matrix<double, 6, 1>& w);
  // The crossing of the line p_W + t d_W with `body`'s (scope: its successors') meshes that the
  // force direction selects. Returns the body crossed or -1.
  int crossSurface(int body, bool successors, const Eigen::Vector3d& p_W,
                   const Eigen::Vector3d& d_W, Eigen::Vector3d* p_WC, Eigen::Vector3d* n_W);
  // Solves the current slots; on failure restores the guesses. Returns true when solved.
  bool solve();
  void restoreGuesses();
  // The unweighted leftover tau - sum J^T f into `target`; returns ||W leftover||.
  double leftover();
  // Some joint row exceeds its threshold, or the base force the detection threshold.
  bool exceeds(const Eigen::VectorXd& tau) const;
  // The wrench [n; f] at `body`'s origin that best explains `target` (J holds the body's
  // Jacobian afterwards), and whether what it leaves is under the thresholds.
  Eigen::Matrix<double, 6, 1> fitWrench(int body);
  bool wrenchExplains(int body);
  // The body a new candidate goes on when the leftover exceeds the thresholds, or -1.
  int growthBody();
  // The line p_W + t d_W crosses body's mesh within 1 mm of p_W.
  bool onMesh(int body, const Eigen::Vector3d& p_W, const Eigen::Vector3d& d_W);
  void report(bool solved);
  /// Slot k's columns depend on the others' (or it shares its body with a merged contact).
  bool notIdentifiable(int k) const;
  /// `ancestor` is `body` or lies on its path to the root.
  bool isAncestor(int ancestor, int body) const;
  /// Slots o and k are both not identifiable and on one chain (one body, or ancestor and
  /// descendant): one group, reported once with its summed wrench.
  bool inGroup(int o, int k) const;
  int parentBody(int body) const;  // -1 for the root
  // The body a group of non-identifiable slots (group[] labels, first its first slot) is
  // reported on: a chain's deepest body, moved up to the first whose joint carries excess torque
  // (not above the chain's shallowest); the deepest common ancestor of a group that is no chain.
  int groupBody(int first) const;
  // Moves the contact strictly below `body` (the first one) onto `body`, its guess from the
  // leftover plus its own wrench. False (nothing changed) when there is none or no guess.
  bool moveUp(int body);
  // Keeps slot k (about to be pruned) in `weak`.
  void keepWeak(int k);
  // Keeps the current slots and unknowns aside (before a growth), and brings them back; restore()
  // returns whether the kept solution was the solver's.
  void snapshot(bool solved);
  bool restore();
  void save(Saved* to, bool solved);
  bool load(const Saved& from);
  // Parsimony: two contacts on one chain (a body and its ancestors, or one body) whose columns
  // the data cannot tell apart (ranks below 5) are one contact when one of them alone explains
  // the residual as the growth judges a contact: the better of the two is kept, with the pair's
  // wrench as its guess (a new one takes the other's id). Repeated while such a pair is left.
  // Returns whether some contact was dropped.
  bool dropDependent(bool* solved);
  // A slot on one chain with slot k, both of rank below 5, or -1 (after contactRanks()).
  int dependentPartner(int k) const;
};

MultiContactEstimator::Impl::Impl(const Observer& o, const MultiContactConfig& c,
                                  std::unique_ptr<Solver> s)
    : obs(o),
      cfg(c),
      solver(std::move(s)),
      robot(o.robot()),
      nv(o.robot().nv()),
      threshold(o.threshold()),
      surfaces(o.robot()),
      branch(o.robot()) {
  if (!solver) fail("expected a solver, got null (hint: proprio::solvers::makeSolver(name))");
  if (cfg.max_contacts < 1 || cfg.max_contacts > kMaxContacts)
    fail("expected max_contacts in [1, " + std::to_string(kMaxContacts) + "], got " +
         std::to_string(cfg.max_contacts));
  if (!(cfg.mu > 0.0 && std::isfinite(cfg.mu)))
    fail("expected mu > 0, got " + std::to_string(cfg.mu));
  if (!(cfg.regularization >= 0.0 && std::isfinite(cfg.regularization)))
    fail("expected regularization >= 0, got " + std::to_string(cfg.regularization));
  if (!(cfg.rank_tolerance > 0.0 && cfg.rank_tolerance < 1.0))
    fail("expected rank_tolerance in (0, 1), got " + std::to_string(cfg.rank_tolerance));
  if (!(cfg.base_moment_arm > 0.0 && std::isfinite(cfg.base_moment_arm)))
    fail("expected base_moment_arm > 0 m, got " + std::to_string(cfg.base_moment_arm));
  if (!(cfg.torque_gain_error >= 0.0 && cfg.torque_gain_error < 1.0))
    fail("expected torque_gain_error in [0, 1), got " + std::to_string(cfg.torque_gain_error));
  if (cfg.surface_rounds < 1)
    fail("expected surface_rounds >= 1, got " + std::to_string(cfg.surface_rounds));
  if (!robot.floating_base) fail("expected a floating-base robot");

  const int dof = robot.dof();
  const int max = cfg.max_contacts;
  base_thresholds = thresholds = obs.jointThresholds();
  weights = Eigen::VectorXd::Zero(nv);
  const double f_thr = std::max(threshold, 1e-9);
  weights.head<3>().setConstant(1.0 / (f_thr * cfg.base_moment_arm));
  weights.segment<3>(3).setConstant(1.0 / f_thr);
  for (int i = 0; i < dof; ++i) weights[6 + i] = 1.0 / std::max(thresholds[i], 1e-6);
  base_weights = weights;
  untrusted.resize(dof);

  prob.reserve(nv, max);
  prob.weights() = weights;
  prob.rho = cfg.regularization * weights.squaredNorm() / nv;
  for (int k = 0; k < max; ++k) {
    ContactSlot& slot = prob.contact(k);
    slot.direction = toProblem(cfg.direction);
    slot.friction_cone = cfg.friction_cone;
    slot.mu = cfg.mu;
  }
  x_by_k.resize(max + 1);
  for (int k = 0; k <= max; ++k) x_by_k[k] = Eigen::VectorXd::Zero(kVariablesPerContact * k);
  info.resize(max);
  tracks.resize(max);
  previous.resize(max);
  weak.resize(max);
  weak_previous.resize(max);
  leaf_bodies.resize(max);
  crossings.reserve(kMaxCrossings);
  ranks.resize(max);
  group.resize(max);
  Bw = Eigen::MatrixXd::Zero(nv, 6 * max);
  N.resize(6 * max, 6 * max);
  rhs.resize(6 * max);
  wrench.resize(6 * max);
  target = weighted = Eigen::VectorXd::Zero(nv);
  r = Eigen::VectorXd::Zero(nv + 3 * max);
  J = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, nv);
  out.contacts.reserve(max);
  for (Saved* saved : {&kept, &trial}) {
    saved->slots.resize(max);
    for (ContactSlot& slot : saved->slots) slot.J_WL.setZero(6, nv);
    saved->info.resize(max);
    saved->x = Eigen::VectorXd::Zero(kVariablesPerContact * max);
  }
  moved_slot.J_WL.setZero(6, nv);

  // Let the solver see (and refuse) its options now rather than on the first contact.
  prob.setNumContacts(1);
  setBody(0, 0);
  solver->setup(prob, cfg.solver);
  setup_contacts = 1;
  prob.setNumContacts(0);
}

void MultiContactEstimator::Impl::setSampleThresholds() {
  for (int n = 0; n < num_untrusted; ++n) {
    const int i = untrusted[n];
    thresholds[i] = base_thresholds[i];
    weights[6 + i] = prob.weights()[6 + i] = base_weights[6 + i];
  }
  num_untrusted = 0;
  if (cfg.torque_gain_error != 0.0) {
    const Eigen::VectorXd& tau = obs.jointTorques();
    const Eigen::VectorXd& tau_tare = obs.tareTorques();
    for (int i = 0; i < robot.dof(); ++i)
      thresholds[i] = base_thresholds[i] + cfg.torque_gain_error * std::abs(tau[i] - tau_tare[i]);
  }
  for (int i = 0; i < robot.dof(); ++i) {
    if (!obs.torqueSaturated(i)) continue;
    untrusted[num_untrusted++] = i;
    thresholds[i] = std::numeric_limits<double>::infinity();
    weights[6 + i] = prob.weights()[6 + i] = 0.0;
  }
}

void MultiContactEstimator::Impl::setBody(int k, int body) {
  ContactSlot& slot = prob.contact(k);
  slot.body = body;
  obs.bodyJacobian(body, &slot.J_WL);
  const Eigen::Isometry3d X = obs.bodyPose(body);
  slot.p_WLo = X.translation();
  slot.R_WL = X.linear();
}

int MultiContactEstimator::Impl::addSlot(int body, int id) {
  const int k = prob.numContacts();
  if (k >= cfg.max_contacts) return -1;
  // Keep the unknowns of the slots already there.
  const Eigen::VectorXd& from = x_by_k[k];
  Eigen::VectorXd& to = x_by_k[k + 1];
  to.head(from.size()) = from;
  to.tail<kVariablesPerContact>().setZero();
  prob.setNumContacts(k + 1);
  setBody(k, body);
  info[k] = SlotInfo();
  info[k].id = id;
  return k;
}

void MultiContactEstimator::Impl::removeSlot(int k) {
  const int K = prob.numContacts();
  const Eigen::VectorXd& from = x_by_k[K];
  Eigen::VectorXd& to = x_by_k[K - 1];
  for (int i = 0, j = 0; i < K; ++i) {
    if (i == k) continue;
    to.segment<kVariablesPerContact>(DistributionProblem::offset(j)) =
        from.segment<kVariablesPerContact>(DistributionProblem::offset(i));
    if (i != j) {
      prob.contact(j) = prob.contact(i);
      info[j] = info[i];
    }
    ++j;
  }
  prob.setNumContacts(K - 1);
}

void MultiContactEstimator::Impl::encodeGuess(int k) {
  prob.setChart(k, info[k].p_W, info[k].n_W);
  prob.encode(k, info[k].p_W, info[k].f_W, &x());
}

void MultiContactEstimator::Impl::restoreGuesses() {
  for (int k = 0; k < prob.numContacts(); ++k) encodeGuess(k);
}

void MultiContactEstimator::Impl::splitWrenches(int first, const Eigen::VectorXd& target_tau) {
  const int K = prob.numContacts();
  const int m = 6 * (K - first);
  for (int k = first; k < K; ++k)
    Bw.middleCols<6>(6 * (k - first)).noalias() =
        weights.asDiagonal() * prob.contact(k).J_WL.transpose();
  weighted = weights.cwiseProduct(target_tau);
  N.resize(m, m);
  N.noalias() = Bw.leftCols(m).transpose() * Bw.leftCols(m);
  rhs.resize(m);
  rhs.noalias() = Bw.leftCols(m).transpose() * weighted;
  // A small ridge keeps an underdetermined split (few rows per wrench) at its least norm.
  const double ridge = 1e-9 * std::max(N.trace() / m, 1e-12);
  N.diagonal().array() += ridge;
  ldlt.compute(N);
  wrench.resize(m);
  wrench = ldlt.solve(rhs);
  if (!wrench.allFinite()) wrench.setZero();
}

int MultiContactEstimator::Impl::crossSurface(int body, bool successors, const Eigen::Vector3d& p_W,
                                              const Eigen::Vector3d& d_W, Eigen::Vector3d* p_WC,
                                              Eigen::Vector3d* n_W) {
  int best_body = -1;
  double best_key = std::numeric_limits<double>::infinity();
  for (int b : obs.subtree(body)) {
    if ((b == body) == successors) continue;
    const MeshQuery& mesh = obs.meshQuery(b);
    if (mesh.empty()) continue;
    const Eigen::Isometry3d X = obs.bodyPose(b);
    const Eigen::Vector3d p_B = X.linear().transpose() * (p_W - X.translation());
    const Eigen::Vector3d d_B = X.linear().transpose() * d_W;
    crossings.clear();
    mesh.crossLine(p_B, d_B, &crossings);
    for (const LineCrossing& c : crossings) {
      double key = 0.0;
      switch (cfg.direction) {
        case MultiContactConfig::Direction::kPush:  // enters the body along f: the first entry
          if (!c.entering) continue;
          key = c.t;
          break;
        case MultiContactConfig::Direction::kPull:  // leaves the body along f: the last exit
          if (c.entering) continue;
          key = -c.t;
          break;
        case MultiContactConfig::Direction::kEither:  // nearest to the foot of the perpendicular
          key = std::abs(c.t);
          break;
      }
      if (key < best_key) {
        best_key = key;
        best_body = b;
        *p_WC = X * c.p;
        *n_W = X.linear() * c.n;
      }
    }
  }
  return best_body;
}

bool MultiContactEstimator::Impl::guessFromWrench(int k, const Eigen::Matrix<double, 6, 1>& w) {
  const Eigen::Vector3d f = w.tail<3>();
  const double f2 = f.squaredNorm();
  if (!(f2 > 1e-12) || !w.allFinite()) return false;
  const Eigen::Vector3d f_hat = f / std::sqrt(f2);
  Eigen::Vector3d m = w.head<3>();
  m -= m.dot(f_hat) * f_hat;  // only the moment normal to f is a point force's
  const int body = prob.contact(k).body;
  const Eigen::Vector3d p_line = prob.contact(k).p_WLo + f.cross(m) / f2;
  Eigen::Vector3d p_WC, n_W;
  int crossed = crossSurface(body, false, p_line, f_hat, &p_WC, &n_W);
  if (crossed < 0) crossed = crossSurface(body, true, p_line, f_hat, &p_WC, &n_W);
  if (crossed < 0) {
    // The line misses: the surface point nearest to it starts the solver. A body without a
    // surface (e.g. a massless link between two joints) carries no contact: the successor with a
    // surface whose point is nearest to the line takes it.
    int on = body;
    if (!surfaces.hasSurface(body)) {
      double nearest = std::numeric_limits<double>::infinity();
      for (int b : obs.subtree(body)) {
        if (b == body || !surfaces.hasSurface(b)) continue;
        const Eigen::Isometry3d X = obs.bodyPose(b);
        Eigen::Vector3d q_B, m_B;
        if (!surfaces.project(b, X.inverse() * p_line, X.linear().transpose() * f_hat, &q_B, &m_B))
          continue;
        const Eigen::Vector3d d = X * q_B - p_line;
        const double dist = (d - d.dot(f_hat) * f_hat).norm();
        if (dist < nearest) {
          nearest = dist;
          on = b;
        }
      }
      if (on != body) setBody(k, on);
    }
    const Eigen::Isometry3d X = obs.bodyPose(on);
    Eigen::Vector3d p_B, n_B;
    if (!surfaces.project(on, X.inverse() * p_line, X.linear().transpose() * f_hat, &p_B, &n_B)) {
      p_B.setZero();
      n_B = -(X.linear().transpose() * f_hat);
    }
    p_WC = X * p_B;
    n_W = X.linear() * n_B;
  } else if (crossed != body) {
    setBody(k, crossed);
  }
  info[k].p_W = p_WC;
  info[k].n_W = n_W;
  info[k].f_W = f;
  info[k].fresh = true;
  encodeGuess(k);
  return true;
}

bool MultiContactEstimator::Impl::solve() {
  const int K = prob.numContacts();
  if (K == 0) return true;
  if (K != setup_contacts) {
    solver->setup(prob, cfg.solver);
    setup_contacts = K;
  }
  prob.clampToBounds(&x());
  const auto start = Clock::now();
  const SolveResult res = solveOnSurface(*solver, prob, surfaces, &x(), cfg.surface_rounds);
  out.solve_seconds += std::chrono::duration<double>(Clock::now() - start).count();
  out.iterations += res.iterations;
  out.solver_status = res.status;
  bool ok = res.status == SolveStatus::kConverged && x().allFinite();
  for (int k = 0; ok && k < K; ++k)
    ok = prob.point(x(), k).allFinite() && prob.force(x(), k).allFinite();
  if (!ok) restoreGuesses();
  return ok;
}

void MultiContactEstimator::Impl::save(Saved* to, bool solved) {
  to->contacts = prob.numContacts();
  to->solved = solved;
  for (int k = 0; k < to->contacts; ++k) {
    to->slots[k] = prob.contact(k);
    to->info[k] = info[k];
  }
  to->x.head(kVariablesPerContact * to->contacts) = x();
}

bool MultiContactEstimator::Impl::load(const Saved& from) {
  prob.setNumContacts(from.contacts);
  for (int k = 0; k < from.contacts; ++k) {
    prob.contact(k) = from.slots[k];
    info[k] = from.info[k];
  }
  x() = from.x.head(kVariablesPerContact * from.contacts);
  return from.solved;
}

void MultiContactEstimator::Impl::snapshot(bool solved) { save(&kept, solved); }
bool MultiContactEstimator::Impl::restore() { return load(kept); }

int MultiContactEstimator::Impl::dependentPartner(int k) const {
  if (ranks[k] >= kVariablesPerContact) return -1;
  const int a = prob.contact(k).body;
  for (int o = 0; o < prob.numContacts(); ++o) {
    if (o == k || ranks[o] >= kVariablesPerContact) continue;
    const int b = prob.contact(o).body;
    if (isAncestor(a, b) || isAncestor(b, a)) return o;
  }
  return -1;
}

bool MultiContactEstimator::Impl::dropDependent(bool* solved) {
  bool dropped = false;
  for (int pass = 0; pass + 1 < cfg.max_contacts && prob.numContacts() > 1; ++pass) {
    prob.contactRanks(x().data(), cfg.rank_tolerance, ranks.data());
    ranks_current = true;
    int a = -1, b = -1;
    for (int k = 0; k < prob.numContacts() && b < 0; ++k)
      if ((b = dependentPartner(k)) >= 0) a = k;
    if (a < 0) break;
    const double full = leftover();
    save(&kept, *solved);
    trial.contacts = -1;
    // Either one takes the pair's wrench (its guess from the wrench that best explains what the
    // other contacts leave, on its body); the better of the two is kept when it passes.
    for (int drop : {a, b}) {
      if (drop == b) load(kept);
      const int keep = drop == a ? b : a;
      leftover();  // into target
      for (int k : {a, b}) {
        const ContactSlot& slot = prob.contact(k);
        const Eigen::Vector3d p = prob.point(x(), k), f = prob.force(x(), k);
        Eigen::Matrix<double, 6, 1> w;
        w << (p - slot.p_WLo).cross(f), f;
        target.noalias() += slot.J_WL.transpose() * w;
      }
      if (!guessFromWrench(keep, fitWrench(prob.contact(keep).body))) continue;
      // A new contact inherits the id of the one it replaces (report() gives it when free).
      if (info[keep].id < 0 && info[keep].heir_of < 0) info[keep].heir_of = info[drop].id;
      removeSlot(drop);
      if (!solve()) continue;
      bool weak = false;
      for (int k = 0; k < prob.numContacts(); ++k)
        weak = weak || !(prob.force(x(), k).norm() >= threshold);
      if (weak) continue;
      const double reduced = leftover();
      // The pair explains the residual no better than one contact: by the growth's own test (a
      // contact stays when it explains at least half of what the others leave), the second
      // contact would not have been added.
      if (exceeds(target) && full < 0.5 * reduced) continue;
      if (trial.contacts < 0 || reduced < trial.leftover) {
        save(&trial, true);
        trial.leftover = reduced;
      }
    }
    if (trial.contacts < 0) {
      load(kept);
      break;
    }
    *solved = load(trial);
    ranks_current = false;
    dropped = true;
  }
  return dropped;
}

double MultiContactEstimator::Impl::leftover() {
  const int K = prob.numContacts();
  prob.residuals(x().data(), r.data(), nullptr);
  if (K == 0) {
    target = prob.tauDelta();
    return weights.cwiseProduct(target).norm();
  }
  target = r.head(nv).cwiseQuotient(weights);
  for (int n = 0; n < num_untrusted; ++n) target[6 + untrusted[n]] = 0.0;  // 0 / 0: not used
  return r.head(nv).norm();
}

bool MultiContactEstimator::Impl::exceeds(const Eigen::VectorXd& tau) const {
  return branch.largestExcess(tau, thresholds) >= 0 || tau.segment<3>(3).norm() > threshold;
}

Eigen::Matrix<double, 6, 1> MultiContactEstimator::Impl::fitWrench(int body) {
  obs.bodyJacobian(body, &J);
  Bw.leftCols<6>().noalias() = weights.asDiagonal() * J.transpose();
  weighted = weights.cwiseProduct(target);
  Eigen::Matrix<double, 6, 6> N6;
  N6.noalias() = Bw.leftCols<6>().transpose() * Bw.leftCols<6>();
  N6.diagonal().array() += 1e-9 * std::max(N6.trace() / 6.0, 1e-12);
  Eigen::Matrix<double, 6, 1> b;
  b.noalias() = Bw.leftCols<6>().transpose() * weighted;
  const Eigen::Matrix<double, 6, 1> w = N6.ldlt().solve(b);
  return w.allFinite() ? w : Eigen::Matrix<double, 6, 1>::Zero();
}

bool MultiContactEstimator::Impl::wrenchExplains(int body) {
  const Eigen::Matrix<double, 6, 1> w = fitWrench(body);
  weighted.noalias() = J.transpose() * w;
  weighted = target - weighted;
  return !exceeds(weighted);
}

int MultiContactEstimator::Impl::growthBody() {
  const int K = prob.numContacts();
  const int j = branch.largestExcess(target, thresholds);
  if (j >= 0) {
    const int b = robot.joints[j].child_body;
    // A contact at or below b whose link alone explains the leftover: a second contact on that
    // link (not separable: it is reported as such).
    const std::vector<int>& below = obs.subtree(b);
    for (int k = 0; k < K; ++k) {
      const int c = prob.contact(k).body;
      if (std::find(below.begin(), below.end(), c) != below.end() && wrenchExplains(c)) return c;
    }
    return b;
  }
  if (target.segment<3>(3).norm() > threshold) {
    for (int k = 0; k < K; ++k)
      if (prob.contact(k).body == 0) return -1;
    return 0;
  }
  return -1;
}

bool MultiContactEstimator::Impl::onMesh(int body, const Eigen::Vector3d& p_W,
                                         const Eigen::Vector3d& d_W) {
  const MeshQuery& mesh = obs.meshQuery(body);
  if (mesh.empty()) return false;
  const Eigen::Isometry3d X = obs.bodyPose(body);
  const Eigen::Vector3d p_B = X.linear().transpose() * (p_W - X.translation());
  crossings.clear();
  mesh.crossLine(p_B, X.linear().transpose() * d_W, &crossings);
  for (const LineCrossing& c : crossings)
    if ((c.p - p_B).norm() <= 1e-3) return true;
  return false;
}

bool MultiContactEstimator::Impl::moveUp(int body) {
  if (body < 0) return false;
  const std::vector<int>& below = obs.subtree(body);
  int k = 0;
  const int K = prob.numContacts();
  while (k < K && (prob.contact(k).body == body ||
                   std::find(below.begin(), below.end(), prob.contact(k).body) == below.end()))
    ++k;
  if (k == K) return false;
  leftover();  // into target
  const ContactSlot& slot = prob.contact(k);
  const Eigen::Vector3d p = prob.point(x(), k), f = prob.force(x(), k);
  Eigen::Matrix<double, 6, 1> w;
  w << (p - slot.p_WLo).cross(f), f;
  target.noalias() += slot.J_WL.transpose() * w;
  moved_slot = slot;  // preallocated: no allocation
  const SlotInfo moved_info = info[k];
  setBody(k, body);
  if (guessFromWrench(k, fitWrench(body))) return true;
  prob.contact(k) = moved_slot;
  info[k] = moved_info;
  return false;
}

void MultiContactEstimator::Impl::keepWeak(int k) {
  const ContactSlot& slot = prob.contact(k);
  int i = 0;
  while (i < num_weak && weak[i].body != slot.body) ++i;
  if (i == static_cast<int>(weak.size())) return;
  if (i == num_weak) ++num_weak;
  Track& t = weak[i];
  t.body = slot.body;
  t.id = -1;
  t.p_B = slot.R_WL.transpose() * (prob.point(x(), k) - slot.p_WLo);
  t.n_B = slot.R_WL.transpose() * slot.R_WChart.col(2);
  t.f_W = prob.force(x(), k);
  t.solved = true;
  t.returning = info[k].id >= 0 || info[k].returning;
}

bool MultiContactEstimator::Impl::notIdentifiable(int k) const {
  return ranks[k] < kVariablesPerContact || info[k].shared;
}

bool MultiContactEstimator::Impl::isAncestor(int ancestor, int body) const {
  for (int b = body; b >= 0;) {
    if (b == ancestor) return true;
    const int j = robot.bodies[b].parent_joint;
    b = j < 0 ? -1 : robot.joints[j].parent_body;
  }
  return false;
}

bool MultiContactEstimator::Impl::inGroup(int o, int k) const {
  if (!notIdentifiable(o) || !notIdentifiable(k)) return false;
  const int a = prob.contact(o).body, b = prob.contact(k).body;
  return isAncestor(a, b) || isAncestor(b, a);
}

int MultiContactEstimator::Impl::parentBody(int body) const {
  const int j = robot.bodies[body].parent_joint;
  return j < 0 ? -1 : robot.joints[j].parent_body;
}

int MultiContactEstimator::Impl::groupBody(int first) const {
  const int K = prob.numContacts();
  // The deepest and the shallowest slot body of a chain; a group that is no chain (siblings under
  // one ancestor) goes on the deepest body that is an ancestor of (or is) every slot's.
  int deepest = prob.contact(first).body, shallowest = deepest;
  bool chain = true;
  for (int o = first + 1; o < K; ++o) {
    if (group[o] != first) continue;
    const int b = prob.contact(o).body;
    if (isAncestor(deepest, b)) {
      deepest = b;
    } else if (!isAncestor(b, deepest)) {
      chain = false;
    }
    if (isAncestor(b, shallowest)) shallowest = b;
  }
  if (!chain) {
    int b = prob.contact(first).body;
    for (; b > 0; b = parentBody(b)) {
      bool all = true;
      for (int o = first; o < K && all; ++o)
        all = group[o] != first || isAncestor(b, prob.contact(o).body);
      if (all) break;
    }
    return std::max(b, 0);
  }
  // Up the chain to the first body whose joint carries excess torque: the joints below it show
  // none, so the group's wrench acts at or above it (a slot moved onto a successor by a surface
  // query takes no wrench there).
  int b = deepest;
  while (b != shallowest && b > 0 && !(branch.ratio(robot.bodies[b].parent_joint) > 1.0))
    b = parentBody(b);
  return b;
}

void MultiContactEstimator::Impl::report(bool solved) {
  const int K = prob.numContacts();
  out.leftover_norm = leftover();
  out.count = 0;
  out.contacts.clear();
  if (K == 0) {
    out.status = MultiStatus::kNoContact;
    out.detected = false;
    num_tracks = 0;
    return;
  }
  if (!ranks_current) prob.contactRanks(x().data(), cfg.rank_tolerance, ranks.data());
  ranks_current = false;

  // Ids: a persisting contact keeps its own; a new one takes the id of the contact it replaces
  // (heir_of) or of a contact that ended on the previous sample on the same body near the same
  // point (both reported at once: they continue a reported contact), else, once it has been
  // solved above the threshold on `debounce` consecutive samples (ObserverConfig::debounce, as the
  // observer's own detection), a fresh id. Until then it is carried (a warm start), unreported.
  const int debounce = obs.config().debounce;
  for (int k = 0; k < K; ++k) {
    if (info[k].id >= 0 || info[k].heir_of < 0) continue;
    bool taken = false;
    for (int o = 0; o < K; ++o) taken = taken || info[o].id == info[k].heir_of;
    if (!taken) info[k].id = info[k].heir_of;
  }
  for (int k = 0; k < K; ++k) {
    if (info[k].id >= 0) continue;
    const Eigen::Vector3d p_W = prob.point(x(), k);
    for (int i = 0; i < num_previous && info[k].id < 0; ++i) {
      const Track& t = previous[i];
      bool taken = false;
      for (int o = 0; o < K; ++o) taken = taken || info[o].id == t.id;
      if (t.id < 0 || taken || t.body != prob.contact(k).body) continue;
      if ((obs.bodyPose(t.body) * t.p_B - p_W).norm() < kRematchDistance) info[k].id = t.id;
    }
    const int needed = info[k].returning ? std::max(debounce, kReturnDebounce) : debounce;
    if (info[k].id < 0 && info[k].age + 1 >= needed) info[k].id = next_id++;
  }

  // Groups of non-identifiable slots: the transitive closure of inGroup() (union-find), each
  // labelled by its first slot.
  for (int k = 0; k < K; ++k) group[k] = k;
  for (int k = 0; k < K; ++k)
    for (int o = k + 1; o < K; ++o) {
      if (!inGroup(o, k)) continue;
      int a = k, b = o;
      while (group[a] != a) a = group[a];
      while (group[b] != b) b = group[b];
      group[std::max(a, b)] = std::min(a, b);
    }
  for (int k = 0; k < K; ++k) {
    int root = k;
    while (group[root] != root) root = group[root];
    group[k] = root;
  }

  bool all_identifiable = true;
  for (int k = 0; k < K; ++k) {
    const ContactSlot& slot = prob.contact(k);
    const Eigen::Vector3d p_W = prob.point(x(), k);
    const Eigen::Vector3d f_W = prob.force(x(), k);
    // Tracks carry every solved slot to the next sample (merged or not).
    Track& t = tracks[k];
    t.body = slot.body;
    t.id = info[k].id;
    t.p_B = slot.R_WL.transpose() * (p_W - slot.p_WLo);
    t.n_B = slot.R_WL.transpose() * slot.R_WChart.col(2);
    t.f_W = f_W;
    t.solved = solved;
    t.age = info[k].age + 1;
    t.returning = info[k].id < 0 && info[k].returning;

    const bool identifiable = !notIdentifiable(k);
    // A group of non-identifiable slots is reported once, with its first slot, under the id of
    // its first member that has one; a contact (or group) without an id is not reported yet.
    int id = info[k].id;
    if (!identifiable) {
      if (group[k] != k) continue;
      for (int o = k; o < K && id < 0; ++o)
        if (group[o] == k) id = info[o].id;
    }
    if (id < 0) continue;
    all_identifiable = all_identifiable && identifiable;
    ContactEstimate c;
    c.id = id;
    c.body = slot.body;
    c.identifiable = identifiable;
    if (identifiable) {
      c.f_W = f_W;
      c.p_WC = p_W;
      c.p_BC = t.p_B;
      c.n_W = (p_W - slot.p_WLo).cross(f_W);
      c.point_on_mesh = f_W.norm() > 0.0 && onMesh(slot.body, p_W, f_W.normalized());
    } else {
      c.body = groupBody(k);
      const Eigen::Vector3d o_W = obs.bodyPose(c.body).translation();
      // The group's summed wrench about the body origin: the split between its slots is
      // arbitrary, their sum is what the residual determines.
      int members = 0;
      for (int o = k; o < K; ++o) {
        if (group[o] != k) continue;
        const Eigen::Vector3d p = prob.point(x(), o), f = prob.force(x(), o);
        c.f_W += f;
        c.n_W += (p - o_W).cross(f);
        ++members;
      }
      // One slot for two contacts on its link (SlotInfo::shared): its point force cannot carry
      // the pair's wrench (the moment along the force), the link's full wrench fitted to what the
      // other contacts leave does.
      if (members == 1 && info[k].shared && c.body == slot.body) {
        leftover();  // into target
        Eigen::Matrix<double, 6, 1> w;
        w << (p_W - slot.p_WLo).cross(f_W), f_W;
        target.noalias() += slot.J_WL.transpose() * w;
        w = fitWrench(slot.body);
        c.f_W = w.tail<3>();
        c.n_W = w.head<3>() + (slot.p_WLo - o_W).cross(c.f_W);
      }
      c.p_WC = o_W;
      c.p_BC.setZero();
      c.point_on_mesh = false;
    }
    out.contacts.push_back(c);
  }
  num_tracks = K;
  out.count = static_cast<int>(out.contacts.size());
  out.detected = out.count > 0;
  out.status = out.count == 0     ? MultiStatus::kNoContact
               : !solved          ? MultiStatus::kFallback
               : all_identifiable ? MultiStatus::kSolved
                                  : MultiStatus::kNotIdentifiable;
}

MultiContactEstimator::MultiContactEstimator(const Observer& observer,
                                             const MultiContactConfig& config,
                                             std::unique_ptr<Solver> solver)
    : impl_(std::make_unique<Impl>(observer, config, std::move(solver))) {}

MultiContactEstimator::~MultiContactEstimator() = default;

const MultiEstimate& MultiContactEstimator::update(const Estimate& single) {
  const auto start = Clock::now();
  Impl& m = *impl_;
  MultiEstimate& out = m.out;
  out.faults = single.faults;
  // A sample the observer dropped: its estimate is the previous one, and so is this one.
  constexpr std::uint32_t kDropped =
      faultBit(InputFault::kRepeatedTime) | faultBit(InputFault::kBackwardTime);
  if ((single.faults & kDropped) && !single.restarted) {
    out.t = single.t;
    out.status = MultiStatus::kHeld;
    out.update_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return out;
  }
  out.t = single.t;
  out.detected = false;
  out.count = 0;
  out.contacts.clear();
  out.candidates = 0;
  out.leftover_norm = 0.0;
  out.solver_status = SolveStatus::kNotRun;
  out.iterations = 0;
  out.solve_seconds = 0.0;
  std::copy(m.tracks.begin(), m.tracks.begin() + m.num_tracks, m.previous.begin());
  m.num_previous = m.num_tracks;
  std::copy(m.weak.begin(), m.weak.begin() + m.num_weak, m.weak_previous.begin());
  m.num_weak_previous = m.num_weak;
  m.num_weak = 0;
  m.prob.setNumContacts(0);
  m.ranks_current = false;

  const auto finish = [&](MultiStatus status) -> const MultiEstimate& {
    out.status = status;
    m.num_tracks = 0;
    out.update_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return out;
  };
  if (single.residual.size() != m.nv || !single.residual.allFinite())
    return finish(MultiStatus::kInputRejected);
  if (m.obs.wrenchSaturated()) {
    // Every row carries the saturated wrench: nothing to report, the tracks wait for the next
    // sample (which starts from them as from this one's).
    std::copy(m.previous.begin(), m.previous.begin() + m.num_previous, m.tracks.begin());
    m.num_tracks = m.num_previous;
    std::copy(m.weak_previous.begin(), m.weak_previous.begin() + m.num_weak_previous,
              m.weak.begin());
    m.num_weak = m.num_weak_previous;
    out.status = MultiStatus::kInputRejected;
    out.update_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return out;
  }
  if (m.obs.calibrating()) return finish(MultiStatus::kNoContact);
  m.setSampleThresholds();
  m.branch.setResidual(single.residual, m.thresholds);
  if (!single.detected && !m.branch.anyExcess()) return finish(MultiStatus::kNoContact);
  m.prob.tauDelta() = single.residual;

  // Candidates: the contacts of the previous sample (warm start from their solution), then the
  // leaves of the excess subtree that none of them covers, then the root body when nothing else
  // explains a detected force.
  // A contact the solver did not solve on the previous sample (a fallback) is no warm start: it
  // keeps its id, its guess is made afresh below.
  for (int i = 0; i < m.num_previous; ++i) {
    const Track& t = m.previous[i];
    if (!t.solved) continue;
    const int k = m.addSlot(t.body, t.id);
    m.info[k].age = t.age;
    m.info[k].returning = t.returning;
    const ContactSlot& slot = m.prob.contact(k);
    m.info[k].p_W = slot.p_WLo + slot.R_WL * t.p_B;
    m.info[k].n_W = slot.R_WL * t.n_B;
    m.info[k].f_W = t.f_W;
    m.encodeGuess(k);
  }
  // A leaf covers a contact at or below it (a contact on a successor of the leaf's body, found
  // by the surface query). A contact on an ancestor of a new leaf stays beside the leaf's new
  // candidate, and the solve and the pruning tell which carries the force: the contact moved down
  // the chain (the leaf takes the ancestor's id when the ancestor is pruned), or the leaf's joint
  // saw a transient (e.g. the stiff ankle of a stance leg under a shin contact) and the leaf is
  // pruned. Only when no slot is free does the ancestor move to the leaf.
  const int leaves = m.branch.leaves(m.cfg.max_contacts, m.leaf_bodies.data());
  for (int i = 0; i < m.num_weak_previous; ++i) {
    const Track& t = m.weak_previous[i];
    // It stands in for the candidate of the leaf it is behind, so only for a leaf that no contact
    // covers yet: beside a contact that covers the leaf it would be a second candidate that no
    // excess torque asks for.
    bool behind_a_leaf = false, covered = false;
    for (int l = 0; l < leaves && !behind_a_leaf; ++l) {
      const std::vector<int>& below = m.obs.subtree(m.leaf_bodies[l]);
      behind_a_leaf = std::find(below.begin(), below.end(), t.body) != below.end();
      for (int k = 0; behind_a_leaf && k < m.prob.numContacts() && !covered; ++k)
        covered = std::find(below.begin(), below.end(), m.prob.contact(k).body) != below.end();
    }
    if (!behind_a_leaf || covered) continue;
    const int k = m.addSlot(t.body, -1);
    if (k < 0) break;
    m.info[k].returning = t.returning;
    const ContactSlot& slot = m.prob.contact(k);
    m.info[k].p_W = slot.p_WLo + slot.R_WL * t.p_B;
    m.info[k].n_W = slot.R_WL * t.n_B;
    m.info[k].f_W = t.f_W;
    m.encodeGuess(k);
  }
  int persisted = m.prob.numContacts();
  for (int i = 0; i < m.num_previous; ++i) {
    if (m.previous[i].solved) continue;
    if (const int k = m.addSlot(m.previous[i].body, m.previous[i].id); k >= 0) {
      m.info[k].age = m.previous[i].age;
      m.info[k].returning = m.previous[i].returning;
    }
  }
  for (int i = 0; i < leaves; ++i) {
    const int leaf = m.leaf_bodies[i];
    const std::vector<int>& below = m.obs.subtree(leaf);
    bool covered = false;
    for (int k = 0; k < m.prob.numContacts() && !covered; ++k)
      covered = std::find(below.begin(), below.end(), m.prob.contact(k).body) != below.end();
    if (covered) continue;
    int ancestor_id = -1;
    for (int k = 0; k < m.prob.numContacts() && ancestor_id < 0; ++k) {
      const std::vector<int>& under = m.obs.subtree(m.prob.contact(k).body);
      if (std::find(under.begin(), under.end(), leaf) != under.end()) ancestor_id = m.info[k].id;
    }
    if (const int k = m.addSlot(leaf, -1); k >= 0) {
      m.info[k].heir_of = ancestor_id;
      continue;
    }
    int inherited = -1;
    for (int k = m.prob.numContacts() - 1; k >= 0; --k) {
      const std::vector<int>& under = m.obs.subtree(m.prob.contact(k).body);
      if (std::find(under.begin(), under.end(), leaf) == under.end()) continue;
      if (inherited < 0) inherited = m.info[k].id;
      m.removeSlot(k);
      if (k < persisted) --persisted;
    }
    if (m.addSlot(leaf, inherited) < 0) break;
  }
  if (m.prob.numContacts() == 0 && single.residual.segment<3>(3).norm() > m.threshold)
    m.addSlot(0, -1);
  out.candidates = m.prob.numContacts();
  if (out.candidates == 0) return finish(MultiStatus::kNoContact);

  // Guesses of the new candidates: the split of what the persisting contacts leave over their
  // wrenches, each wrench's line of action crossed with the body's surface.
  if (m.prob.numContacts() > persisted) {
    m.target = single.residual;
    for (int k = 0; k < persisted; ++k) {
      const ContactSlot& slot = m.prob.contact(k);
      Eigen::Matrix<double, 6, 1> w;
      w << (m.info[k].p_W - slot.p_WLo).cross(m.info[k].f_W), m.info[k].f_W;
      m.target.noalias() -= slot.J_WL.transpose() * w;
    }
    m.splitWrenches(persisted, m.target);
    const int K = m.prob.numContacts();
    Eigen::Matrix<double, 6 * kMaxContacts, 1> split;
    split.head(6 * (K - persisted)) = m.wrench;
    for (int k = K - 1; k >= persisted; --k)
      if (!m.guessFromWrench(k, split.segment<6>(6 * (k - persisted)))) m.removeSlot(k);
  }

  // Solve, prune the contacts under the detection threshold, grow one when the leftover still
  // exceeds the thresholds and a slot is free.
  bool solved = true, grown = false, judging = false, moved = false;
  int grown_on = -1;
  double before = 0.0;
  for (int round = 0; round < 2 * m.cfg.max_contacts + 2 && m.prob.numContacts() > 0; ++round) {
    solved = m.solve();
    bool pruned = false;
    for (int k = m.prob.numContacts() - 1; k >= 0; --k)
      if (!(m.prob.force(m.x(), k).norm() >= m.threshold)) {
        if (solved) m.keepWeak(k);
        m.removeSlot(k);
        pruned = true;
      }
    if (pruned) continue;
    if (judging) {
      // A grown contact stays only when it explains at least half of what was left over (a
      // transient the model cannot explain is not a contact).
      if (m.leftover() < 0.5 * before) break;
      solved = m.restore();
      // No second contact explains the leftover above a contact: that contact may be on the
      // wrong link (e.g. moved to a successor's leaf by a one-sample transient, then carried on).
      // Tried on the growth body instead, judged the same way.
      if (moved || !m.moveUp(grown_on)) break;
      moved = true;
      continue;
    }
    if (!grown && m.prob.numContacts() < m.cfg.max_contacts) {
      before = m.leftover();
      if (m.exceeds(m.target)) {
        const int body = m.growthBody();
        // A contact pruned this sample is what the leftover shows on its branch: grown back, it
        // would only be solved into another local minimum (see Impl::weak).
        bool was_pruned = false;
        for (int i = 0; i < m.num_weak && body >= 0; ++i) {
          const std::vector<int>& below = m.obs.subtree(body);
          was_pruned =
              was_pruned || std::find(below.begin(), below.end(), m.weak[i].body) != below.end();
        }
        if (was_pruned) break;
        bool on_a_contact = false;
        for (int k = 0; k < m.prob.numContacts(); ++k)
          if (m.prob.contact(k).body == body && m.wrenchExplains(body)) {
            m.info[k].shared = true;
            on_a_contact = true;
          }
        if (on_a_contact) break;  // not separable: no second point to solve for
        if (body >= 0) {
          m.snapshot(solved);
          const int k = m.addSlot(body, -1);
          const Eigen::Matrix<double, 6, 1> w = m.fitWrench(body);
          grown = true;
          grown_on = body;
          if (m.guessFromWrench(k, w)) {
            judging = true;
            continue;
          }
          m.removeSlot(k);
        }
      }
    }
    break;
  }
  // A warm start carries its basin from sample to sample, a wrong one too: a contact solved onto
  // a wrong point (e.g. in a one-sample transient during a ramp) keeps a leftover far above the
  // thresholds on every later sample. When the result still exceeds them, the same slots are
  // solved again from the linear split of the whole residual, and the fit that leaves less is
  // kept.
  if (persisted > 0 && m.prob.numContacts() > 0) {
    const double warm = m.leftover();
    if (warm > kRestartLeftover && m.exceeds(m.target)) {
      m.snapshot(solved);
      const int K = m.prob.numContacts();
      m.splitWrenches(0, single.residual);
      Eigen::Matrix<double, 6 * kMaxContacts, 1> split;
      split.head(6 * K) = m.wrench;
      bool guessed = true;
      for (int k = 0; k < K && guessed; ++k)
        guessed = m.guessFromWrench(k, split.segment<6>(6 * k));
      bool strong = guessed && m.solve();
      // The same links: the restart looks for another basin of the same contacts (a link change
      // is the growth's and the pruning's to make, judged on their own tests).
      for (int k = 0; k < K && strong; ++k)
        strong = m.prob.force(m.x(), k).norm() >= m.threshold &&
                 m.prob.contact(k).body == m.kept.slots[k].body;
      if (strong && m.leftover() < warm)
        solved = true;
      else
        solved = m.restore();
    }
  }
  m.dropDependent(&solved);
  m.report(solved);
  out.update_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

void MultiContactEstimator::reset() {
  impl_->num_tracks = impl_->num_previous = 0;
  impl_->num_weak = impl_->num_weak_previous = 0;
  impl_->next_id = 0;
  impl_->prob.setNumContacts(0);
}

const MultiContactConfig& MultiContactEstimator::config() const { return impl_->cfg; }
const Solver& MultiContactEstimator::solver() const { return *impl_->solver; }

}  // namespace proprio::mc
