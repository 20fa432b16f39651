// libdcmpc_alloc_counter.so: a tiny LD_PRELOAD library that counts heap allocations per thread.
//
// It replaces the C allocation functions (malloc, calloc, realloc, reallocarray, free,
// posix_memalign, aligned_alloc, memalign, valloc, pvalloc) by wrappers that forward to glibc's
// __libc_* entry points and count every successful allocation in a thread-local counter.
// libstdc++'s operator new calls malloc, so C++ allocations are counted too. The count is read
// with dlsym(RTLD_DEFAULT, "dcmpc_alloc_count") (bindings/bench.cpp), so the extension works with
// or without this library: without it, allocations are reported as "not measured".
//
// Use only through LD_PRELOAD (`dcmpc bench` re-executes itself with it on Linux): loaded later
// with dlopen, its malloc would not interpose the process's allocator.
#include <cerrno>
#include <cstddef>
#include <cstdint>

extern "C" {
void* __libc_malloc(std::size_t n);
void* __libc_calloc(std::size_t count, std::size_t n);
void* __libc_realloc(void* p, std::size_t n);
void* __libc_memalign(std::size_t alignment, std::size_t n);
void* __libc_valloc(std::size_t n);
void* __libc_pvalloc(std::size_t n);
void __libc_free(void* p);
}

namespace {
// initial-exec: a preloaded library's TLS lives in the static TLS block, so reading the counter
// never calls __tls_get_addr (which could itself allocate) from inside malloc.
__attribute__((tls_model("initial-exec"))) thread_local long tls_allocations = 0;
inline void* note(void* p) noexcept {
  if (p != nullptr) ++tls_allocations;
  return p;
}
}  // namespace

extern "C" {
__attribute__((visibility("default"))) long dcmpc_alloc_count() noexcept { return tls_allocations; }

__attribute__((visibility("default"))) void* malloc(std::size_t n) noexcept { return note(__libc_malloc(n)); }
__attribute__((visibility("default"))) void* calloc(std::size_t count, std::size_t n) noexcept {
  return note(__libc_calloc(count, n));
}
__attribute__((visibility("default"))) void* realloc(void* p, std::size_t n) noexcept {
  return note(__libc_realloc(p, n));
}
__attribute__((visibility("default"))) void* reallocarray(void* p, std::size_t count, std::size_t n) noexcept {
  if (n != 0 && count > SIZE_MAX / n) {
    errno = ENOMEM;
    return nullptr;
  }
  return note(__libc_realloc(p, count * n));
}
__attribute__((visibility("default"))) void free(void* p) noexcept { __libc_free(p); }
__attribute__((visibility("default"))) void* memalign(std::size_t alignment, std::size_t n) noexcept {
  return note(__libc_memalign(alignment, n));
}
__attribute__((visibility("default"))) void* aligned_alloc(std::size_t alignment, std::size_t n) noexcept {
  return note(__libc_memalign(alignment, n));
}
__attribute__((visibility("default"))) int posix_memalign(void** out, std::size_t alignment, std::size_t n) noexcept {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(alignment, n);
  if (p == nullptr) return ENOMEM;
  ++tls_allocations;
  *out = p;
  return 0;
}
__attribute__((visibility("default"))) void* valloc(std::size_t n) noexcept { return note(__libc_valloc(n)); }
__attribute__((visibility("default"))) void* pvalloc(std::size_t n) noexcept { return note(__libc_pvalloc(n)); }
}  // extern "C"
