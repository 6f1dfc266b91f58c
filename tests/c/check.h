/* The C tests' one assertion: CHECK(c) prints the file, line and expression of a failed check and
 * counts it in `failures`; the test's main returns non-zero when any failed. C99, no framework. */
#ifndef SEAMSTREAM_TESTS_C_CHECK_H
#define SEAMSTREAM_TESTS_C_CHECK_H
#include <stdio.h>

static int failures;
#define CHECK(c)                                                            \
  do {                                                                      \
    if (!(c)) {                                                             \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #c); \
      ++failures;                                                           \
    }                                                                       \
  } while (0)

#endif
