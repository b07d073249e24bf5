#include "colonsim/model.hpp"

#include <algorithm>
#include <numeric>

namespace colonsim {

int Model::add_body(std::string name) {
  body_names.push_back(std::move(name));
  return static_cast<int>(body_names.size()) - 1;
}

int Model::add_nodes(int body, const std::vector<Vec3>& x0, const std::vector<double>& mass) {
  const int first = static_cast<int>(nodes.size());
  for (std::size_t i = 0; i < x0.size(); ++i) {
    nodes.x0.push_back(x0[i]);
    nodes.x.push_back(x0[i]);
    nodes.v.push_back(Vec3::Zero());
    nodes.mass.push_back(i < mass.size() ? mass[i] : 0.0);
    nodes.body.push_back(body);
  }
  return first;
}

void SlotGather::build(std::size_t n_nodes, const std::vector<int>& item_nodes, int nk) {
  nk_ = nk;
  offset_.assign(n_nodes + 1, 0);
  for (int id : item_nodes) {
    if (id >= 0 && static_cast<std::size_t>(id) < n_nodes) ++offset_[id + 1];
  }
  std::partial_sum(offset_.begin(), offset_.end(), offset_.begin());
  slot_.assign(offset_.back(), 0);
  std::vector<int> fill(offset_.begin(), offset_.end() - 1);
  for (std::size_t s = 0; s < item_nodes.size(); ++s) {  // increasing s: sorted per node
    const int id = item_nodes[s];
    if (id >= 0 && static_cast<std::size_t>(id) < n_nodes) slot_[fill[id]++] = static_cast<int>(s);
  }
}

void SlotGather::add_vec3(const Vec3* slots, std::size_t n0, std::size_t n1, Vec3* f) const {
  const std::size_t end = std::min(n1, offset_.size() - 1);
  for (std::size_t i = n0; i < end; ++i) {
    Vec3 acc = Vec3::Zero();
    for (int k = offset_[i]; k < offset_[i + 1]; ++k) acc += slots[slot_[k]];
    f[i] += acc;
  }
}

void SlotGather::add_item_scalar(const double* per_item, std::size_t n0, std::size_t n1,
                                 double* k) const {
  const std::size_t end = std::min(n1, offset_.size() - 1);
  for (std::size_t i = n0; i < end; ++i) {
    double acc = 0.0;
    for (int j = offset_[i]; j < offset_[i + 1]; ++j) acc += per_item[slot_[j] / nk_];
    k[i] += acc;
  }
}

void SlotGather::add_slot_scalar(const double* per_slot, std::size_t n0, std::size_t n1,
                                 double* k) const {
  const std::size_t end = std::min(n1, offset_.size() - 1);
  for (std::size_t i = n0; i < end; ++i) {
    double acc = 0.0;
    for (int j = offset_[i]; j < offset_[i + 1]; ++j) acc += per_slot[slot_[j]];
    k[i] += acc;
  }
}

std::size_t SlotGather::memory_bytes() const {
  return (offset_.size() + slot_.size()) * sizeof(int);
}

}  // namespace colonsim
