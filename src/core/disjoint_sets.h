// Union-find over dense indices [0, n): the one implementation every stage that groups things
// (surfaces, charts, islands, seams) uses.
//
// Deterministic: when two sets join, the smaller root index becomes the root, so a set's root is
// always its smallest member and results never depend on the order of unions. Finds halve the
// path (each visited node points to its grandparent), which keeps trees flat without ranks.
#pragma once

#include <cstdint>
#include <numeric>
#include <vector>

namespace lightbake {

class DisjointSets {
 public:
  explicit DisjointSets(std::size_t n) : parent_(n) {
    std::iota(parent_.begin(), parent_.end(), std::uint32_t(0));
  }

  std::size_t size() const { return parent_.size(); }

  // The set's root: its smallest member.
  std::uint32_t find(std::uint32_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }

  // Joins the sets of a and b; true when they were apart.
  bool unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    if (a < b)
      parent_[b] = a;
    else
      parent_[a] = b;
    return true;
  }

  // Every element's set as a dense number from 0, numbered in the order of the sets' smallest
  // members; `count` gets the number of sets.
  std::vector<std::uint32_t> denseLabels(std::uint32_t* count = nullptr) {
    std::vector<std::uint32_t> label(parent_.size());
    std::uint32_t next = 0;
    for (std::uint32_t i = 0; i < parent_.size(); ++i) {
      const std::uint32_t root = find(i);
      label[i] = root == i ? next++ : label[root];
    }
    if (count) *count = next;
    return label;
  }

 private:
  std::vector<std::uint32_t> parent_;
};

}  // namespace lightbake
