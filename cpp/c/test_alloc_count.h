/* For the C API's test programs (test_pdcal_c.c, test_pdcal_c_described.c), included once by
 * each: malloc, calloc, realloc and free replaced by counting wrappers (glibc's __libc_*
 * underneath), which also see every C++ operator new of the engine; they count while
 * `counting` is set. And CHECK(cond, printf-arguments), which counts the failures. */
#ifndef PDCAL_TEST_ALLOC_COUNT_H
#define PDCAL_TEST_ALLOC_COUNT_H
#include <stdio.h>
#include <stdlib.h>

extern void* __libc_malloc(size_t);
extern void* __libc_calloc(size_t, size_t);
extern void* __libc_realloc(void*, size_t);
extern void __libc_free(void*);
static volatile int counting = 0;
static volatile long allocations = 0;
void* malloc(size_t n) {
  if (counting) ++allocations;
  return __libc_malloc(n);
}
void* calloc(size_t a, size_t b) {
  if (counting) ++allocations;
  return __libc_calloc(a, b);
}
void* realloc(void* p, size_t n) {
  if (counting) ++allocations;
  return __libc_realloc(p, n);
}
void free(void* p) {
  if (counting && p) ++allocations;
  __libc_free(p);
}

static int failures = 0;
#define CHECK(cond, ...)                        \
  do {                                          \
    if (!(cond)) {                              \
      ++failures;                               \
      fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__); \
      fprintf(stderr, __VA_ARGS__);             \
      fprintf(stderr, "\n");                    \
    }                                           \
  } while (0)

#endif /* PDCAL_TEST_ALLOC_COUNT_H */
