#pragma once
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "pcsim/solver/component.hpp"

namespace pcsim {

// The assembled DAE: components, the fixed Jacobian pattern and the constant linear part.
class Model {
 public:
  template <class C, class... Args>
  C& add(Args&&... args) {
    if (finalized_) throw std::logic_error("Model::add after finalize()");
    auto c = std::make_unique<C>(std::forward<Args>(args)...);
    C& ref = *c;
    components_.push_back(std::move(c));
    return ref;
  }
  // Assigns offsets, builds the CSC pattern (linear part + every nonlinear entry) once.
  void finalize();
  bool finalized() const { return finalized_; }

  Index size() const { return n_; }
  const CscPattern& pattern() const { return pattern_; }
  const std::vector<std::unique_ptr<Component>>& components() const { return components_; }
  // Component that owns unknown i (for error messages).
  const Component* owner(Index i) const;
  // What unknown i is, in its owning component's words (the step report's, the errors').
  std::string describe_unknown(Index i) const;

  std::vector<double> differential_ids() const;
  std::vector<double> initial_guess() const;
  std::vector<int> unknown_kinds() const;
  std::vector<double> unknown_levers() const;  // 0 where a component declares none

  void residual(double t, const double* y, const double* yp, double* r) const;
  // values (pattern order) = dF/dy + cj dF/dy'.
  void jacobian(double t, const double* y, const double* yp, double cj, double* values) const;

  int n_roots() const { return n_roots_; }
  void roots(double t, const double* y, const double* yp, double* g) const;
  // Component and local index of global root i.
  std::pair<const Component*, int> root_owner(int i) const;

  // Earliest scheduled event after t (infinity if none); apply those due at t.
  double next_event_time(double t) const;
  void apply_events(double t, double* y, double* yp);

  const std::vector<OutputInfo>& output_info() const { return outputs_; }
  void evaluate_outputs(double t, const double* y, const double* yp, double* out) const;

  // Dense copies of the constant parts, for tests and for eigen-analysis from Python.
  const std::vector<double>& a0_values() const { return a0_; }
  const std::vector<double>& a1_values() const { return a1_; }

 private:
  std::vector<std::unique_ptr<Component>> components_;
  bool finalized_ = false;
  Index n_ = 0;
  CscPattern pattern_;
  std::vector<double> a0_, a1_;  // constant parts on the pattern
  // The same constant parts as compact row-major copies (nonzeros only) for the residual,
  // which runs far more often than the Jacobian.
  struct Csr {
    std::vector<Index> ptr, col;
    std::vector<double> val;
    void build(const CscPattern& p, const std::vector<double>& v);
  };
  // r = A0 y + A1 y' in one pass over r (both have one row per unknown)
  static void multiply_pair(const Csr& a0, const double* y, const Csr& a1, const double* yp,
                            double* r);
  Csr r0_, r1_;
  int n_roots_ = 0;
  std::vector<int> root_offsets_;
  std::vector<OutputInfo> outputs_;
  std::vector<size_t> output_offsets_;
};

}  // namespace pcsim
