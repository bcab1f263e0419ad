/* The few HAL/RTAPI functions pdcalkins.c calls, for running the module's own functions
 * outside rtapi_app (bench_pdcalkins). hal_malloc hands out a static arena, as HAL's shared
 * memory would; messages go to stderr. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "rtapi.h"
#include "hal.h"

static char arena[4096];
static size_t used = 0;

int hal_init(const char* name) { (void)name; return 1; }
int hal_exit(int comp_id) { (void)comp_id; return 0; }
int hal_ready(int comp_id) { (void)comp_id; return 0; }
void* hal_malloc(long int size) {
  size_t n = ((size_t)size + 15) & ~(size_t)15;
  if (used + n > sizeof arena) return 0;
  void* p = arena + used;
  used += n;
  memset(p, 0, n);
  return p;
}
static int new_pin(void** addr) {
  void* p = hal_malloc(sizeof(double));
  if (!p) return -1;
  *addr = p;
  return 0;
}
int hal_pin_float_newf(hal_pin_dir_t dir, hal_float_t** a, int comp_id, const char* fmt, ...) {
  (void)dir; (void)comp_id; (void)fmt;
  return new_pin((void**)a);
}
int hal_pin_u32_newf(hal_pin_dir_t dir, hal_u32_t** a, int comp_id, const char* fmt, ...) {
  (void)dir; (void)comp_id; (void)fmt;
  return new_pin((void**)a);
}
int hal_pin_s32_newf(hal_pin_dir_t dir, hal_s32_t** a, int comp_id, const char* fmt, ...) {
  (void)dir; (void)comp_id; (void)fmt;
  return new_pin((void**)a);
}
void rtapi_print_msg(msg_level_t level, const char* fmt, ...) {
  va_list ap;
  if (level > RTAPI_MSG_ERR) return;
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
}
