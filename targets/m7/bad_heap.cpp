// Deliberately non-conforming image (rins-m7-bad-heap, not built by default): it uses malloc and
// operator new, so the post-link check (check_image.cmake) must fail its build. tests/target builds it
// and expects exactly that failure, which proves the symbol check can fail.
#include <cstdlib>
#include <new>

volatile int g_n = 4;

// The system calls newlib's malloc/abort need, so that the image links and the post-link check (not
// the linker) is what rejects it.
extern "C" {
void* _sbrk(int) { return reinterpret_cast<void*>(-1); }
void _exit(int) {
  for (;;) {
  }
}
int _kill(int, int) { return -1; }
int _getpid() { return 1; }
void* __dso_handle = nullptr;
}

int* volatile g_keep_new = nullptr;  // escapes, so the compiler cannot elide the allocations
void* volatile g_keep_malloc = nullptr;

int bad_throw_if_asked();

int main() {
  if (bad_throw_if_asked() < 0) return 2;
  g_keep_malloc = std::malloc(static_cast<std::size_t>(g_n));
  g_keep_new = new int[static_cast<std::size_t>(g_n)];  // throwing new: pulls in __cxa_throw
  return (g_keep_malloc != nullptr && g_keep_new != nullptr) ? 0 : 1;
}
