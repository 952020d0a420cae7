// Asking the system for huge pages under a large array about to be filled. Where Linux's transparent
// huge pages are granted on request ("madvise", a common default), each 2 MiB then costs one page
// fault instead of 512, and on a virtual machine the faults, not the writes, are most of the time it
// takes to fill tens of megabytes. Only whole huge pages inside the array are asked for, so an array
// smaller than one is left alone; elsewhere than on Linux it does nothing.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dpa/detail/platform.hpp"

#if DPA_MEMORY_ADVICE
#include <sys/mman.h>
#endif

namespace dpa::detail {

inline void advise_huge_pages([[maybe_unused]] void* data, [[maybe_unused]] std::size_t bytes) {
#if DPA_MEMORY_ADVICE && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t huge_page = std::uintptr_t{1} << 21;
  const auto start = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (start + huge_page - 1) & ~(huge_page - 1);
  const std::uintptr_t last = (start + bytes) & ~(huge_page - 1);
  if (last > first) ::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);  // a hint: a refusal changes nothing
#endif
}

}  // namespace dpa::detail
