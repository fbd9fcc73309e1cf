// Part of the deliberately bad image rins-m7-bad-heap: compiled with -fexceptions (set in
// CMakeLists.txt), it throws, so the image links the C++ exception runtime (__cxa_throw, the
// personality routine, the unwinder) and the post-link check must reject it.
volatile int g_throw = 0;

int bad_throw_if_asked() {
  if (g_throw != 0) throw g_throw;
  try {
    return g_throw + 1;
  } catch (...) {
    return -1;
  }
}
