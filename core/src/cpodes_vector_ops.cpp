// CPodes' vector arithmetic on Simbody's vectors as raw loops.
//
// What it replaces. Simbody's CPodes (libSimTKmath, its bundled SUNDIALS 2.x) does its vector
// arithmetic through SUNDIALS' generic entry points (N_VLinearSum, N_VScale, ...), which dispatch
// to the vector's ops table. For the N_Vectors CPodes makes from SimTK::Vector (nvector_SimTK,
// ops table N_Vector_Ops_SimTK::Ops) N_VLinearSum is `z = a*x + b*y` on SimTK::Vector: two
// temporaries a*x and b*y, each allocated and scaled element by element through SimTK's virtual
// matrix helpers, the second added to the first, the sum copied into z; N_VScale and N_VAbs go
// the same way. On the plant's 87-element state that is about 21 000 instructions per
// N_VLinearSum: callgrind (session 10) counted 3.38 G of BM_SweepDynamicFriction's 23.66 G trial
// loop in N_VLinearSum (158 000 calls) and 0.35 G in N_VScale; of BM_PlantTrials/1/1's 17.85 G,
// 2.76 G, 0.27 G and 0.06 G (N_VAbs). The other entry points are raw loops in Simbody already, or
// rare.
//
// How. libSimTKmath calls the entry points through its PLT, so the definitions below, exported
// from libproprio_core (which the process's symbol search reaches before libSimTKmath, its
// dependency), are the ones CPodes calls. Each does the arithmetic in one loop over the raw arrays
// when every vector is a SimTK N_Vector (its ops table is N_Vector_Ops_SimTK::Ops, found by dlsym
// of the table's exported name) with contiguous data of one size, and the output's array is
// either the same as an input's or overlaps none. Anything else (another SUNDIALS' vectors, a
// strided or mis-sized vector, partly overlapping arrays, the loops switched off) goes to the next
// definition in the process (dlsym(RTLD_NEXT): libSimTKmath's own), unchanged. Interposing the
// entry points was preferred over rewriting the ops table's pointers: the table is a const object
// of Simbody's, shared by every SimTK vector in the process, and writing it is undefined
// behaviour; the interposed entry points leave Simbody's data alone and decide per call.
//
// Why it is safe. The loops do SimTK's operations in SimTK's order, per element, with no
// contraction into fused multiply-adds (this file is compiled with -ffp-contract=off):
// N_VLinearSum z[i] = x[i]*a + y[i]*b (SimTK scales each temporary in place, then adds the second
// to the first; no special case for a or b of 0 or 1), N_VScale z[i] = x[i]*c, N_VAbs
// z[i] = |x[i]|. The results are the same bits; an output that is also an input reads each
// element before writing it, as the temporaries did.
//
// How it is checked. detail::checkCPodesVectorOps runs CPodes on a small linear system and, on
// the vectors CPodes hands its Jacobian callback, compares every loop's bits with both the next
// definition's and the ops table's own function's, for scalars including 0, -0, 1, -1 and arrays
// including zeros of both signs, infinities, subnormals and overflowing values, with the output
// separate from, equal to, or shared by the inputs; on hand-built strided, partly overlapping,
// mis-sized and foreign vectors the loops must refuse (and the forwarded result be Simbody's).
// tests/core/test_cpodes_vector_ops.cpp runs it, asserts the interposition is active in the test
// binaries, and that plant trajectories are the same bits with the loops switched off.
// detail::fastCPodesVectorOps tells whether the process's entry points are these; if they are not
// (a link order putting libSimTKmath first), the plant runs as before, slower.
// PROPRIO_CPODES_FAST_VECTOR_OPS=0 in the environment starts the process with the loops off.
// Under sanitizers the mechanism is the same (dlsym, plain loads and stores).
#include <dlfcn.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <random>
#include <vector>

#include "cpodes_layout.h"
#include "proprio/core/plant.h"

namespace proprio::detail {

namespace {

using LinearSumFn = void (*)(double, void*, double, void*, void*);
using ScaleFn = void (*)(double, void*, void*);
using UnaryFn = void (*)(void*, void*);

/// The process's SimTK ops table and the next definitions of the entry points replaced here
/// (libSimTKmath's; without one, the SimTK table's own functions, which are what libSimTKmath's
/// entry points call for SimTK vectors).
struct Resolved {
  const NVectorOpsView* simtk = nullptr;
  LinearSumFn linear_sum = nullptr;
  ScaleFn scale = nullptr;
  UnaryFn abs = nullptr;
  std::atomic<bool> enabled{true};

  Resolved() {
    // The global scope, or (libproprio_core opened with RTLD_LOCAL) the objects after this one.
    constexpr char kOps[] = "_ZN18N_Vector_Ops_SimTK3OpsE";
    void* ops = dlsym(RTLD_DEFAULT, kOps);
    simtk = static_cast<const NVectorOpsView*>(ops != nullptr ? ops : dlsym(RTLD_NEXT, kOps));
    next(&linear_sum, "N_VLinearSum", simtk ? simtk->linear_sum : nullptr);
    next(&scale, "N_VScale", simtk ? simtk->scale : nullptr);
    next(&abs, "N_VAbs", simtk ? simtk->abs : nullptr);
    const char* env = std::getenv("PROPRIO_CPODES_FAST_VECTOR_OPS");
    if (env != nullptr && std::strcmp(env, "0") == 0) enabled = false;
  }

  template <class Fn>
  static void next(Fn* fn, const char* name, Fn table) {
    *fn = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, name));
    if (*fn == nullptr) *fn = table;
  }
};

Resolved& resolved() {
  static Resolved r;
  return r;
}

/// The next definition, which must exist when an N_Vector reaches the entry point (whoever made it
/// defined the entry points too).
template <class Fn>
Fn forward(Fn fn) {
  if (fn == nullptr) {
    std::fputs("proprio: no SUNDIALS N_Vector entry point to forward to\n", stderr);
    std::abort();
  }
  return fn;
}

/// The array of a SimTK N_Vector with contiguous data (nullptr for anything else).
struct Array {
  double* p = nullptr;
  int n = 0;
};

Array array(void* v, const NVectorOpsView* simtk, bool write) {
  const auto* nv = static_cast<const NVectorView*>(v);
  if (nv == nullptr || nv->ops != simtk || nv->content == nullptr) return {};
  const auto* content = static_cast<const NVectorContentView*>(nv->content);
  SimTK::Vector* data = content->data;
  if (data == nullptr || (write && content->treat_as_const) || !data->hasContiguousData())
    return {};
  const int n = data->size();
  if (n <= 0) return {};
  return {write ? data->updContiguousScalarData()
                : const_cast<double*>(data->getContiguousScalarData()),
          n};
}

/// Whether the output's array may be written element by element while reading the input's: the
/// same array, or disjoint ones.
bool separable(const Array& out, const Array& in) {
  if (out.p == in.p) return true;
  const auto o = reinterpret_cast<std::uintptr_t>(out.p),
             i = reinterpret_cast<std::uintptr_t>(in.p);
  const std::uintptr_t bytes = static_cast<std::uintptr_t>(out.n) * sizeof(double);
  return o + bytes <= i || i + bytes <= o;
}

/// The arrays of the output and inputs, when the fast loops apply to them.
bool arrays(void* z, Array* az, void* x, Array* ax, void* y = nullptr, Array* ay = nullptr) {
  const Resolved& r = resolved();
  if (r.simtk == nullptr || !r.enabled.load(std::memory_order_relaxed)) return false;
  *az = array(z, r.simtk, true);
  *ax = array(x, r.simtk, false);
  if (az->p == nullptr || ax->p == nullptr || ax->n != az->n || !separable(*az, *ax)) return false;
  if (ay == nullptr) return true;
  *ay = array(y, r.simtk, false);
  return ay->p != nullptr && ay->n == az->n && separable(*az, *ay);
}

bool fastLinearSum(double a, void* x, double b, void* y, void* z) {
  Array az, ax, ay;
  if (!arrays(z, &az, x, &ax, y, &ay)) return false;
  for (int i = 0; i < az.n; ++i) az.p[i] = ax.p[i] * a + ay.p[i] * b;
  return true;
}

bool fastScale(double c, void* x, void* z) {
  Array az, ax;
  if (!arrays(z, &az, x, &ax)) return false;
  for (int i = 0; i < az.n; ++i) az.p[i] = ax.p[i] * c;
  return true;
}

bool fastAbs(void* x, void* z) {
  Array az, ax;
  if (!arrays(z, &az, x, &ax)) return false;
  for (int i = 0; i < az.n; ++i) az.p[i] = std::fabs(ax.p[i]);
  return true;
}

void linearSum(double a, void* x, double b, void* y, void* z) {
  if (!fastLinearSum(a, x, b, y, z)) forward(resolved().linear_sum)(a, x, b, y, z);
}
void scale(double c, void* x, void* z) {
  if (!fastScale(c, x, z)) forward(resolved().scale)(c, x, z);
}
void absolute(void* x, void* z) {
  if (!fastAbs(x, z)) forward(resolved().abs)(x, z);
}

// ---------------------------------------------------------------------------------------------
// The check

/// The SimTK::Vector of a SimTK N_Vector.
SimTK::Vector& vectorOf(void* v) {
  return *static_cast<NVectorContentView*>(static_cast<NVectorView*>(v)->content)->data;
}

std::vector<double> valuesOf(void* v) {
  const SimTK::Vector& x = vectorOf(v);
  std::vector<double> out(x.size());
  for (int i = 0; i < x.size(); ++i) out[i] = x[i];
  return out;
}

bool sameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

/// Inputs with every kind of double the arithmetic treats specially, then seeded draws.
std::vector<double> pattern(int n, unsigned seed) {
  const double specials[] = {0.0,    -0.0,      1.0,   -1.0,     HUGE_VAL, -HUGE_VAL,
                             5e-324, -2.5e-310, 1e308, -1.7e308, 0.1,      -3.0};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-30, 30);
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) {
    const int k = static_cast<int>((i + seed) % (2 * std::size(specials)));
    v[i] = k < static_cast<int>(std::size(specials)) ? specials[k]
                                                     : std::ldexp(mantissa(rng), exponent(rng));
  }
  return v;
}

class Checker {
 public:
  Checker(void* x, void* y, void* z, void* cp_y, void* cp_f)
      : x_(x), y_(y), z_(z), cp_y_(cp_y), cp_f_(cp_f), n_(vectorOf(x).size()) {}

  /// Every operation, with the output separate from, equal to, or shared by the inputs, and on
  /// CPodes' state and derivative as inputs.
  void run(CPodesVectorOpsCheck* out) {
    const Resolved& r = resolved();
    const NVectorOpsView* t = r.simtk;
    const double scalars[] = {0.0, -0.0, 1.0, -1.0, 0.5, -2.75e-3, 1.3e5, 1e300, -7.1e-301};
    for (double a : scalars) {
      for (double b : scalars) {
        for (Alias m : kAliases)
          compare(
              out, m, [&](void* x, void* y, void* z) { r.linear_sum(a, x, b, y, z); },
              [&](void* x, void* y, void* z) { t->linear_sum(a, x, b, y, z); },
              [&](void* x, void* y, void* z) { return fastLinearSum(a, x, b, y, z); });
      }
      for (Alias m : kAliases)
        compare(
            out, m, [&](void* x, void*, void* z) { r.scale(a, x, z); },
            [&](void* x, void*, void* z) { t->scale(a, x, z); },
            [&](void* x, void*, void* z) { return fastScale(a, x, z); });
    }
    for (Alias m : kAliases)
      compare(
          out, m, [&](void* x, void*, void* z) { r.abs(x, z); },
          [&](void* x, void*, void* z) { t->abs(x, z); },
          [&](void* x, void*, void* z) { return fastAbs(x, z); });
    forwarding(out);
  }

 private:
  enum class Alias { kSeparate, kOutIsX, kOutIsY, kAllSame, kCPodesInputs };
  static constexpr Alias kAliases[] = {Alias::kSeparate, Alias::kOutIsX, Alias::kOutIsY,
                                       Alias::kAllSame, Alias::kCPodesInputs};

  /// Sets the inputs and returns the operands for the aliasing `m`.
  void operands(Alias m, void** x, void** y, void** z) {
    const std::vector<double> px = pattern(n_, 1), py = pattern(n_, 8);
    for (int i = 0; i < n_; ++i) {
      vectorOf(x_)[i] = px[i];
      vectorOf(y_)[i] = py[i];
      vectorOf(z_)[i] = -4.0;
    }
    *x = m == Alias::kCPodesInputs ? cp_y_ : x_;
    *y = m == Alias::kCPodesInputs ? cp_f_ : m == Alias::kAllSame ? x_ : y_;
    *z = m == Alias::kOutIsX || m == Alias::kAllSame ? x_ : m == Alias::kOutIsY ? y_ : z_;
  }

  /// The operation by the next definition, by the SimTK table's function and by the fast loop:
  /// the fast loop must take it, and all three must agree to the bit.
  template <class Lib, class Table, class Fast>
  void compare(CPodesVectorOpsCheck* out, Alias m, Lib lib, Table table, Fast fast) {
    void *x, *y, *z;
    operands(m, &x, &y, &z);
    lib(x, y, z);
    const std::vector<double> by_lib = valuesOf(z);
    operands(m, &x, &y, &z);
    table(x, y, z);
    const std::vector<double> by_table = valuesOf(z);
    operands(m, &x, &y, &z);
    const bool took = fast(x, y, z);
    const std::vector<double> by_fast = valuesOf(z);
    ++out->compared;
    if (took) ++out->fast;
    if (sameBits(by_lib, by_table) && sameBits(by_lib, by_fast)) ++out->identical;
  }

  /// Vectors the fast loops must leave to the next definition, built as nvector_SimTK builds a
  /// writable reference to a SimTK::Vector: a strided output and an output whose array overlaps
  /// the input's in part (the next definition's result must come out); inputs of another size
  /// and a vector of another N_Vector kind (refused; Simbody asserts on the former).
  void forwarding(CPodesVectorOpsCheck* out) {
    const Resolved& r = resolved();
    auto* simtk = const_cast<NVectorOpsView*>(r.simtk);
    for (bool strided_case : {true, false}) {
      std::vector<double> results[2];
      for (int pass = 0; pass < 2; ++pass) {
        std::vector<double> strided_data(2 * n_, 0.5), base(n_ + 1);
        for (int i = 0; i <= n_; ++i) base[i] = 0.25 * i - 3.0;
        SimTK::Vector strided(n_, 2, strided_data.data(), true), in(n_, 1.5),
            shifted_in(n_, base.data(), true), shifted_out(n_, base.data() + 1, true);
        NVectorContentView cx{false, false, strided_case ? &in : &shifted_in};
        NVectorContentView cz{false, false, strided_case ? &strided : &shifted_out};
        NVectorView nx{&cx, simtk}, nz{&cz, simtk};
        if (pass == 0) {
          r.linear_sum(2.0, &nx, -1.0, &nx, &nz);
        } else {
          ++out->forward_cases;
          if (!fastLinearSum(2.0, &nx, -1.0, &nx, &nz)) ++out->forwarded;
          linearSum(2.0, &nx, -1.0, &nx, &nz);
        }
        results[pass] = valuesOf(&nz);
      }
      ++out->forward_compared;
      if (sameBits(results[0], results[1])) ++out->forward_identical;
    }
    SimTK::Vector shorter(n_ - 1, -2.5);
    NVectorContentView cs{false, false, &shorter};
    NVectorView ns{&cs, simtk};
    ++out->forward_cases;
    if (!fastLinearSum(1.0, &ns, 1.0, y_, z_) && !fastScale(2.0, &ns, z_) && !fastAbs(&ns, z_))
      ++out->forwarded;
    NVectorOpsView other_ops{};
    double other_content = 0.0;
    NVectorView other{&other_content, &other_ops};
    ++out->forward_cases;
    if (!fastScale(3.0, &other, &other) && !fastLinearSum(1.0, x_, 1.0, &other, z_) &&
        other_content == 0.0)
      ++out->forwarded;
  }

  void *x_, *y_, *z_, *cp_y_, *cp_f_;
  int n_;
};

constexpr int kCheckSize = 87;

class Decay final : public SimTK::CPodesSystem {
  int explicitODE(SimTK::Real, const SimTK::Vector& y, SimTK::Vector& ydot) const override {
    for (int i = 0; i < y.size(); ++i) ydot[i] = -(1.0 + i) * y[i];
    return SimTK::CPodes::Success;
  }
};

struct CheckRun {
  CPodesVectorOpsCheck result;
  bool done = false;
};

int checkJacobian(int n, double, void* y, void* fy, void* jac, void* data, void* tmp1, void* tmp2,
                  void* tmp3) {
  auto* run = static_cast<CheckRun*>(data);
  auto* J = static_cast<DlsMatView*>(jac);
  if (n != kCheckSize || J->type != 1 || J->M != n || J->N != n || J->ldim < n)
    return SimTK::CPodes::UnrecoverableError;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) J->data[i + j * J->ldim] = i == j ? -(1.0 + i) : 0.0;
  const NVectorOpsView* simtk = resolved().simtk;
  for (void* v : {y, fy, tmp1, tmp2, tmp3})
    if (static_cast<NVectorView*>(v)->ops != simtk || vectorOf(v).size() != n)
      return SimTK::CPodes::UnrecoverableError;
  if (!run->done) {
    run->done = true;
    run->result.cpodes_vectors = true;
    Checker(tmp1, tmp2, tmp3, y, fy).run(&run->result);
  }
  return SimTK::CPodes::Success;
}

}  // namespace

bool fastCPodesVectorOps() {
  const Resolved& r = resolved();
  if (r.simtk == nullptr || !r.enabled.load(std::memory_order_relaxed)) return false;
  Dl_info own{}, used{};
  if (dladdr(reinterpret_cast<void*>(&resolved), &own) == 0) return false;
  for (const char* name : {"N_VLinearSum", "N_VScale", "N_VAbs"}) {
    void* fn = dlsym(RTLD_DEFAULT, name);
    if (fn == nullptr || dladdr(fn, &used) == 0 || used.dli_fbase != own.dli_fbase) return false;
  }
  return true;
}

void setFastCPodesVectorOps(bool on) { resolved().enabled.store(on, std::memory_order_relaxed); }

CPodesVectorOpsCheck checkCPodesVectorOps() {
  CheckRun run;
  if (resolved().simtk == nullptr) return run.result;
  Decay system;
  SimTK::CPodes cpodes(SimTK::CPodes::ExplicitODE, SimTK::CPodes::BDF, SimTK::CPodes::Newton);
  SimTK::Vector y(kCheckSize, 1.0), yp(kCheckSize, 0.0);
  double abs_tol = 1e-6;
  if (cpodes.init(system, 0.0, y, yp, SimTK::CPodes::ScalarScalar, 1e-4, &abs_tol) !=
      SimTK::CPodes::Success)
    return run.result;
  cpodes.lapackDense(kCheckSize);
  cpodes.dlsSetJacFn(reinterpret_cast<void*>(&checkJacobian), &run);
  double t = 0.0;
  cpodes.step(0.01, &t, y, yp, SimTK::CPodes::Normal);
  return run.result;
}

}  // namespace proprio::detail

// The SUNDIALS entry points (sundials_nvector.h's signatures, N_Vector as void*).
extern "C" {

__attribute__((visibility("default"))) void N_VLinearSum(double a, void* x, double b, void* y,
                                                         void* z) {
  proprio::detail::linearSum(a, x, b, y, z);
}
__attribute__((visibility("default"))) void N_VScale(double c, void* x, void* z) {
  proprio::detail::scale(c, x, z);
}
__attribute__((visibility("default"))) void N_VAbs(void* x, void* z) {
  proprio::detail::absolute(x, z);
}

}  // extern "C"
