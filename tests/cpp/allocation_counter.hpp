#pragma once
// Heap-allocation counter for tests (zero-allocation checks of real-time code paths).
//
// Usage: in exactly ONE translation unit of a test binary write
//
//     #define DCMPC_DEFINE_ALLOCATION_COUNTER
//     #include "allocation_counter.hpp"
//
// which replaces every replaceable global allocation function of that binary: operator new /
// new[] (plain, nothrow, aligned, aligned + nothrow) and operator delete / delete[] (plain,
// nothrow, sized, aligned, sized + aligned, aligned + nothrow). Other translation units of the
// same binary include the header without the macro and only use the counters and the guard.
//
// On glibc (Linux) the C allocation functions are counted as well: malloc, calloc, realloc,
// memalign, posix_memalign, aligned_alloc, valloc, pvalloc and free are replaced by forwarding
// wrappers around glibc's __libc_* entry points. This matters for Eigen, whose dynamic-size
// storage uses std::malloc directly and would otherwise be invisible. Define
// DCMPC_ALLOCATION_COUNTER_NO_MALLOC_HOOK to count only operator new / delete; the hook is also
// off under AddressSanitizer / ThreadSanitizer / MemorySanitizer (they own malloc) and on other C
// libraries. malloc_counted() tells which mode the binary was built in.
//
// Counting: every successful allocation increments a per-thread counter (thread_local, so
// allocations made by other threads, e.g. a test framework's worker, never leak into a
// measurement) and a process-wide atomic counter. Measure with a scoped guard:
//
//     dcmpc::test::AllocationGuard guard;      // snapshot of this thread's counters
//     controller.compute(in, out);             // code under test (no assertions inside!)
//     EXPECT_EQ(guard.allocations(), 0);       // allocations made by this thread since the snapshot
//
// Keep gtest assertions outside the measured region: a failing assertion allocates its message.
// Note that the compiler may elide a new/delete pair of a new-expression (C++14 [expr.new]); the
// counter sees only allocations that actually reach the global allocation functions, which is
// what matters for real-time code.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>

namespace dcmpc {
namespace test {

/// Counters of allocation-function calls (allocations that returned memory) and deallocations.
struct AllocationCounts {
  std::int64_t allocations = 0;    ///< successful operator new / new[] calls (all variants)
  std::int64_t deallocations = 0;  ///< operator delete / delete[] calls with a non-null pointer
  std::int64_t bytes = 0;          ///< total bytes requested by the counted allocations
};

namespace detail {
// Constant-initialised, trivially destructible thread-local storage: safe to touch from inside
// operator new at any point of a thread's life (no dynamic TLS initialisation or destructor).
struct ThreadCounters {
  std::int64_t allocations;
  std::int64_t deallocations;
  std::int64_t bytes;
};
inline thread_local ThreadCounters tls_counters = {0, 0, 0};
inline std::atomic<std::int64_t> global_allocations{0};
inline std::atomic<std::int64_t> global_deallocations{0};
/// Set by the defining translation unit; false if the replacement is missing from the binary.
inline std::atomic<bool> replacement_installed{false};
inline std::atomic<bool> malloc_hook_installed{false};

inline void note_allocation(std::size_t n) noexcept {
  ++tls_counters.allocations;
  tls_counters.bytes += static_cast<std::int64_t>(n);
  global_allocations.fetch_add(1, std::memory_order_relaxed);
}
inline void note_deallocation(void* p) noexcept {
  if (p == nullptr) return;
  ++tls_counters.deallocations;
  global_deallocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace detail

/// Counters of the calling thread since it started.
inline AllocationCounts thread_allocation_counts() noexcept {
  return {detail::tls_counters.allocations, detail::tls_counters.deallocations, detail::tls_counters.bytes};
}
/// Allocations of all threads since the process started.
inline std::int64_t global_allocation_count() noexcept {
  return detail::global_allocations.load(std::memory_order_relaxed);
}
/// True when the binary contains the replacement (DCMPC_DEFINE_ALLOCATION_COUNTER in one TU).
inline bool allocation_counter_installed() noexcept {
  return detail::replacement_installed.load(std::memory_order_relaxed);
}
/// True when the C allocation functions (malloc & co., used e.g. by Eigen) are counted too.
inline bool malloc_counted() noexcept { return detail::malloc_hook_installed.load(std::memory_order_relaxed); }

/// Scoped snapshot of the calling thread's counters; reports what happened since construction
/// (or since the last reset()). Cheap, never allocates, not copyable.
class AllocationGuard {
 public:
  AllocationGuard() noexcept : start_(thread_allocation_counts()) {}
  AllocationGuard(const AllocationGuard&) = delete;
  AllocationGuard& operator=(const AllocationGuard&) = delete;

  std::int64_t allocations() const noexcept { return thread_allocation_counts().allocations - start_.allocations; }
  std::int64_t deallocations() const noexcept {
    return thread_allocation_counts().deallocations - start_.deallocations;
  }
  std::int64_t bytes() const noexcept { return thread_allocation_counts().bytes - start_.bytes; }
  void reset() noexcept { start_ = thread_allocation_counts(); }

 private:
  AllocationCounts start_;
};

}  // namespace test
}  // namespace dcmpc

// ---------------------------------------------------------------------------------------------
// The replacement allocation functions (exactly one TU per binary).
#ifdef DCMPC_DEFINE_ALLOCATION_COUNTER
#ifdef DCMPC_ALLOCATION_COUNTER_DEFINED
#error "allocation_counter.hpp: DCMPC_DEFINE_ALLOCATION_COUNTER defined twice in one translation unit"
#endif
#define DCMPC_ALLOCATION_COUNTER_DEFINED

#if defined(_WIN32)
#include <malloc.h>
#endif

#if !defined(DCMPC_ALLOCATION_COUNTER_NO_MALLOC_HOOK) && defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && \
    !defined(__SANITIZE_THREAD__)
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define DCMPC_ALLOCATION_COUNTER_SANITIZER 1
#endif
#endif
#ifndef DCMPC_ALLOCATION_COUNTER_SANITIZER
#define DCMPC_ALLOCATION_COUNTER_MALLOC_HOOK 1
#endif
#endif

#ifdef DCMPC_ALLOCATION_COUNTER_MALLOC_HOOK
// glibc's own allocator entry points (exported since GLIBC_2.2.5).
extern "C" {
void* __libc_malloc(std::size_t n);
void* __libc_calloc(std::size_t count, std::size_t n);
void* __libc_realloc(void* p, std::size_t n);
void* __libc_memalign(std::size_t alignment, std::size_t n);
void* __libc_valloc(std::size_t n);
void* __libc_pvalloc(std::size_t n);
void __libc_free(void* p);
}
#endif

namespace dcmpc {
namespace test {
namespace detail {

// Uncounted allocation primitives used by operator new / delete (which count themselves).
inline void* raw_alloc(std::size_t n, std::size_t alignment) noexcept {
  if (n == 0) n = 1;
#ifdef DCMPC_ALLOCATION_COUNTER_MALLOC_HOOK
  if (alignment <= alignof(std::max_align_t)) return __libc_malloc(n);
  return __libc_memalign(alignment, n);
#else
  if (alignment <= alignof(std::max_align_t)) return std::malloc(n);
#if defined(_WIN32)
  return _aligned_malloc(n, alignment);
#else
  void* p = nullptr;
  if (alignment < sizeof(void*)) alignment = sizeof(void*);
  return posix_memalign(&p, alignment, n) == 0 ? p : nullptr;
#endif
#endif
}

inline void raw_free(void* p, std::size_t alignment) noexcept {
#ifdef DCMPC_ALLOCATION_COUNTER_MALLOC_HOOK
  (void)alignment;
  __libc_free(p);
#else
#if defined(_WIN32)
  if (alignment > alignof(std::max_align_t)) {
    _aligned_free(p);
    return;
  }
#else
  (void)alignment;
#endif
  std::free(p);
#endif
}

// operator new semantics: retry through the new-handler, throw std::bad_alloc without one.
inline void* counted_new(std::size_t n, std::size_t alignment) {
  for (;;) {
    if (void* p = raw_alloc(n, alignment)) {
      note_allocation(n);
      return p;
    }
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

inline void* counted_new_nothrow(std::size_t n, std::size_t alignment) noexcept {
  try {
    return counted_new(n, alignment);
  } catch (...) {
    return nullptr;
  }
}

inline void counted_delete(void* p, std::size_t alignment) noexcept {
  if (p == nullptr) return;
  note_deallocation(p);
  raw_free(p, alignment);
}

struct InstallMarker {
  InstallMarker() noexcept {
    replacement_installed.store(true, std::memory_order_relaxed);
#ifdef DCMPC_ALLOCATION_COUNTER_MALLOC_HOOK
    malloc_hook_installed.store(true, std::memory_order_relaxed);
#endif
  }
};
inline const InstallMarker install_marker{};

constexpr std::size_t kDefaultAlign = 0;  // "not over-aligned"
inline std::size_t align_of(std::align_val_t a) noexcept { return static_cast<std::size_t>(a); }

}  // namespace detail
}  // namespace test
}  // namespace dcmpc

// Replaceable allocation functions ([new.delete.single], [new.delete.array]). They must not be
// inline and must live in the global namespace.
void* operator new(std::size_t n) { return dcmpc::test::detail::counted_new(n, dcmpc::test::detail::kDefaultAlign); }
void* operator new[](std::size_t n) { return dcmpc::test::detail::counted_new(n, dcmpc::test::detail::kDefaultAlign); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  return dcmpc::test::detail::counted_new_nothrow(n, dcmpc::test::detail::kDefaultAlign);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return dcmpc::test::detail::counted_new_nothrow(n, dcmpc::test::detail::kDefaultAlign);
}
void* operator new(std::size_t n, std::align_val_t a) {
  return dcmpc::test::detail::counted_new(n, dcmpc::test::detail::align_of(a));
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return dcmpc::test::detail::counted_new(n, dcmpc::test::detail::align_of(a));
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return dcmpc::test::detail::counted_new_nothrow(n, dcmpc::test::detail::align_of(a));
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return dcmpc::test::detail::counted_new_nothrow(n, dcmpc::test::detail::align_of(a));
}

void operator delete(void* p) noexcept { dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::kDefaultAlign); }
void operator delete[](void* p) noexcept { dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::kDefaultAlign); }
void operator delete(void* p, const std::nothrow_t&) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::kDefaultAlign);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::kDefaultAlign);
}
void operator delete(void* p, std::size_t) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::kDefaultAlign);
}
void operator delete[](void* p, std::size_t) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::kDefaultAlign);
}
void operator delete(void* p, std::align_val_t a) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::align_of(a));
}
void operator delete[](void* p, std::align_val_t a) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::align_of(a));
}
void operator delete(void* p, std::size_t, std::align_val_t a) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::align_of(a));
}
void operator delete[](void* p, std::size_t, std::align_val_t a) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::align_of(a));
}
void operator delete(void* p, std::align_val_t a, const std::nothrow_t&) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::align_of(a));
}
void operator delete[](void* p, std::align_val_t a, const std::nothrow_t&) noexcept {
  dcmpc::test::detail::counted_delete(p, dcmpc::test::detail::align_of(a));
}

#ifdef DCMPC_ALLOCATION_COUNTER_MALLOC_HOOK
// The C allocation functions (glibc supports replacing them in the executable: "Replacing malloc"
// in the glibc manual). Each forwards to glibc and counts like operator new.
extern "C" {
void* malloc(std::size_t n) noexcept {
  void* p = __libc_malloc(n);
  if (p != nullptr) dcmpc::test::detail::note_allocation(n);
  return p;
}
void* calloc(std::size_t count, std::size_t n) noexcept {
  void* p = __libc_calloc(count, n);
  if (p != nullptr) dcmpc::test::detail::note_allocation(count * n);
  return p;
}
// realloc of an existing block counts as one allocation and one deallocation (it may move the
// block; either way it is a heap operation a real-time path must not do).
void* realloc(void* old, std::size_t n) noexcept {
  void* p = __libc_realloc(old, n);
  if (old != nullptr && (p != nullptr || n == 0)) dcmpc::test::detail::note_deallocation(old);
  if (p != nullptr) dcmpc::test::detail::note_allocation(n);
  return p;
}
void* memalign(std::size_t alignment, std::size_t n) noexcept {
  void* p = __libc_memalign(alignment, n);
  if (p != nullptr) dcmpc::test::detail::note_allocation(n);
  return p;
}
void* aligned_alloc(std::size_t alignment, std::size_t n) noexcept {
  void* p = __libc_memalign(alignment, n);
  if (p != nullptr) dcmpc::test::detail::note_allocation(n);
  return p;
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) noexcept {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return 22;  // EINVAL
  void* p = __libc_memalign(alignment, n);
  if (p == nullptr) return 12;  // ENOMEM
  dcmpc::test::detail::note_allocation(n);
  *out = p;
  return 0;
}
void* valloc(std::size_t n) noexcept {
  void* p = __libc_valloc(n);
  if (p != nullptr) dcmpc::test::detail::note_allocation(n);
  return p;
}
void* pvalloc(std::size_t n) noexcept {
  void* p = __libc_pvalloc(n);
  if (p != nullptr) dcmpc::test::detail::note_allocation(n);
  return p;
}
void free(void* p) noexcept {
  dcmpc::test::detail::note_deallocation(p);
  __libc_free(p);
}
}  // extern "C"
#endif  // DCMPC_ALLOCATION_COUNTER_MALLOC_HOOK

#endif  // DCMPC_DEFINE_ALLOCATION_COUNTER
