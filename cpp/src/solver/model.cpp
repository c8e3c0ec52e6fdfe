#include "pcsim/solver/model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pcsim {

namespace {
void scatter(const CscPattern& p, const Triplets& t, std::vector<double>& v) {
  v.assign(p.nnz(), 0.0);
  for (size_t k = 0; k < t.val.size(); ++k) v[p.slot(t.row[k], t.col[k])] += t.val[k];
}
}  // namespace

void Model::Csr::build(const CscPattern& p, const std::vector<double>& v) {
  const Index n = p.n();
  ptr.assign(n + 1, 0);
  for (Index k = 0; k < p.nnz(); ++k)
    if (v[k] != 0.0) ptr[p.rowidx()[k] + 1]++;
  for (Index i = 0; i < n; ++i) ptr[i + 1] += ptr[i];
  col.resize(ptr[n]);
  val.resize(ptr[n]);
  std::vector<Index> next(ptr.begin(), ptr.end() - 1);
  for (Index j = 0; j < n; ++j)
    for (Index k = p.colptr()[j]; k < p.colptr()[j + 1]; ++k)
      if (v[k] != 0.0) {
        const Index q = next[p.rowidx()[k]]++;
        col[q] = j;
        val[q] = v[k];
      }
}

void Model::multiply_pair(const Csr& a0, const double* y, const Csr& a1, const double* yp,
                          double* r) {
  const Index n = static_cast<Index>(a0.ptr.size()) - 1;
  for (Index i = 0; i < n; ++i) {
    double s = 0;
    for (Index q = a0.ptr[i]; q < a0.ptr[i + 1]; ++q) s += a0.val[q] * y[a0.col[q]];
    for (Index q = a1.ptr[i]; q < a1.ptr[i + 1]; ++q) s += a1.val[q] * yp[a1.col[q]];
    r[i] = s;
  }
}

void Model::finalize() {
  if (finalized_) return;
  n_ = 0;
  for (auto& c : components_) {
    c->set_offset(n_);
    n_ += c->size();
  }
  if (n_ == 0) throw std::invalid_argument("model has no unknowns");
  Triplets t0, t1;
  PatternBuilder pb;
  for (auto& c : components_) {
    c->linear_part(t0, t1);
    c->pattern(pb);
  }
  std::vector<std::pair<Index, Index>> entries = pb.entries();
  for (size_t k = 0; k < t0.val.size(); ++k) entries.emplace_back(t0.row[k], t0.col[k]);
  for (size_t k = 0; k < t1.val.size(); ++k) entries.emplace_back(t1.row[k], t1.col[k]);
  // The diagonal is always present: KLU needs a structurally nonsingular matrix and the
  // static solve adds regularisation there if asked.
  for (Index i = 0; i < n_; ++i) entries.emplace_back(i, i);
  pattern_ = CscPattern(n_, entries);
  scatter(pattern_, t0, a0_);
  scatter(pattern_, t1, a1_);
  r0_.build(pattern_, a0_);
  r1_.build(pattern_, a1_);

  n_roots_ = 0;
  root_offsets_.clear();
  outputs_.clear();
  output_offsets_.clear();
  for (auto& c : components_) {
    root_offsets_.push_back(n_roots_);
    n_roots_ += c->n_roots();
    output_offsets_.push_back(outputs_.size());
    for (auto& o : c->outputs()) outputs_.push_back(o);
  }
  finalized_ = true;
}

const Component* Model::owner(Index i) const {
  for (auto& c : components_)
    if (i >= c->offset() && i < c->offset() + c->size()) return c.get();
  return nullptr;
}

std::string Model::describe_unknown(Index i) const {
  const Component* c = owner(i);
  return c ? c->describe_unknown(i - c->offset()) : "row " + std::to_string(i);
}

std::vector<double> Model::differential_ids() const {
  std::vector<double> id(n_);
  for (auto& c : components_) c->differential_ids(id.data() + c->offset());
  return id;
}

std::vector<int> Model::unknown_kinds() const {
  std::vector<int> k(n_);
  for (auto& c : components_) c->unknown_kinds(k.data() + c->offset());
  return k;
}

std::vector<double> Model::unknown_levers() const {
  std::vector<double> l(n_, 0.0);
  for (auto& c : components_) c->unknown_levers(l.data() + c->offset());
  return l;
}

std::vector<double> Model::initial_guess() const {
  std::vector<double> y(n_);
  for (auto& c : components_) c->initial_guess(y.data() + c->offset());
  return y;
}

void Model::residual(double t, const double* y, const double* yp, double* r) const {
  multiply_pair(r0_, y, r1_, yp, r);
  for (auto& c : components_) c->residual(t, y, yp, r);
}

void Model::jacobian(double t, const double* y, const double* yp, double cj,
                     double* values) const {
  const Index nnz = pattern_.nnz();
  for (Index k = 0; k < nnz; ++k) values[k] = a0_[k] + cj * a1_[k];
  JacobianSink sink(pattern_, values);
  for (auto& c : components_) c->jacobian(t, y, yp, cj, sink);
}

void Model::roots(double t, const double* y, const double* yp, double* g) const {
  for (size_t i = 0; i < components_.size(); ++i)
    if (components_[i]->n_roots() > 0) components_[i]->roots(t, y, yp, g + root_offsets_[i]);
}

std::pair<const Component*, int> Model::root_owner(int i) const {
  for (size_t k = components_.size(); k-- > 0;)
    if (i >= root_offsets_[k] && components_[k]->n_roots() > 0)
      return {components_[k].get(), i - root_offsets_[k]};
  return {nullptr, -1};
}

double Model::next_event_time(double t) const {
  double te = HUGE_VAL;
  for (auto& c : components_) te = std::min(te, c->next_event_time(t));
  return te;
}

void Model::apply_events(double t, double* y, double* yp) {
  // an event is due when its time is t up to round-off of the stop time
  const double tol = 1e-12 * std::max(1.0, std::abs(t));
  for (auto& c : components_)
    if (c->next_event_time(t - tol) <= t + tol) c->apply_event(t, y, yp);
}

void Model::evaluate_outputs(double t, const double* y, const double* yp, double* out) const {
  for (size_t i = 0; i < components_.size(); ++i)
    components_[i]->evaluate_outputs(t, y, yp, out + output_offsets_[i]);
}

}  // namespace pcsim
