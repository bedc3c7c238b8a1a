// Test helper: counts every global operator new of the test binary (include in one file only).
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace emtc::test {
inline std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  ++emtc::test::g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
