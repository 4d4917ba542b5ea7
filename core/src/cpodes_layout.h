// The layouts of Simbody 3.7's bundled SUNDIALS CPODES structures proprio reads without
// Simbody's private headers (sundials_direct.h's DlsMat, sundials_nvector.h's N_Vector and its
// ops table, nvector_SimTK.h's N_Vector content): mirrored here field by field, and used only
// after checks against what the caller knows (sizes, the ops table's address). Internal to the
// Simbody adapter.
#pragma once

#include <Simbody.h>

namespace proprio::detail {

struct DlsMatView {
  int type, M, N, ldim, mu, ml, s_mu;
  double* data;
  int ldata;
  double** cols;
};

struct NVectorView {
  void* content;
  void* ops;
};

/// N_Vector_SimTK's content (every N_Vector whose ops is N_Vector_Ops_SimTK::Ops).
struct NVectorContentView {
  bool treat_as_const, own_vector;
  SimTK::Vector* data;
};

/// sundials_nvector.h's _generic_N_Vector_Ops (SUNDIALS 2.x, as bundled with Simbody 3.7): the
/// implementations behind the generic N_V* entry points, in their declaration order.
struct NVectorOpsView {
  void* clone;
  void* clone_empty;
  void* destroy;
  void* space;
  void* get_array_pointer;
  void* set_array_pointer;
  void (*linear_sum)(double, void*, double, void*, void*);
  void* constant;
  void* prod;
  void* div;
  void (*scale)(double, void*, void*);
  void (*abs)(void*, void*);
  void* inv;
  void* add_const;
  void* dot_prod;
  void* max_norm;
  void* wrms_norm;
  void* wrms_norm_mask;
  void* min;
  void* wl2_norm;
  void* l1_norm;
  void* compare;
  void* inv_test;
  void* constr_mask;
  void* min_quotient;
};

}  // namespace proprio::detail
