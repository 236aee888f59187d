#pragma once
// Counts calls of the replaceable global operator new in the test binary, so that a test can
// prove a code path performs no heap allocation.

#include <cstddef>

namespace wtsim::test {

std::size_t allocation_count() noexcept;

// Counts the allocations made between construction and count().
class AllocationGuard {
 public:
  AllocationGuard() noexcept : start_(allocation_count()) {}
  std::size_t count() const noexcept { return allocation_count() - start_; }

 private:
  std::size_t start_;
};

}  // namespace wtsim::test
