/* The few HAL/RTAPI functions kinematics modules call, for running a module's own functions
 * outside rtapi_app: pdcalkins.c linked in (bench_pdcalkins), or a module loaded with dlopen
 * (tests/linuxcnc/kins_harness.c). hal_malloc hands out a static arena, as HAL's shared memory
 * would; pins are kept by name (hal_stub_pin finds one, as `setp` would); messages go to
 * stderr. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "rtapi.h"
#include "hal.h"

#define HAL_STUB_MAX_PINS 512
static char arena[HAL_STUB_MAX_PINS * 16];
static size_t used = 0;
static char pin_names[HAL_STUB_MAX_PINS][64];
static void* pin_addresses[HAL_STUB_MAX_PINS];
static int n_pins = 0;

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
static int new_pin(const char* name, void** addr) {
  void* p;
  if (n_pins >= HAL_STUB_MAX_PINS || !(p = hal_malloc(sizeof(double)))) return -1;
  snprintf(pin_names[n_pins], sizeof pin_names[n_pins], "%s", name);
  pin_addresses[n_pins++] = p;
  *addr = p;
  return 0;
}
void* hal_stub_pin(const char* name) {
  for (int i = 0; i < n_pins; ++i)
    if (strcmp(pin_names[i], name) == 0) return pin_addresses[i];
  return 0;
}
#define HAL_STUB_PIN(kind, type)                                                              \
  int hal_pin_##kind##_new(const char* name, hal_pin_dir_t dir, type** a, int comp_id) {      \
    (void)dir;                                                                                \
    (void)comp_id;                                                                            \
    return new_pin(name, (void**)a);                                                          \
  }                                                                                           \
  int hal_pin_##kind##_newf(hal_pin_dir_t dir, type** a, int comp_id, const char* fmt, ...) { \
    char name[64];                                                                            \
    va_list ap;                                                                               \
    (void)dir;                                                                                \
    (void)comp_id;                                                                            \
    va_start(ap, fmt);                                                                        \
    vsnprintf(name, sizeof name, fmt, ap);                                                    \
    va_end(ap);                                                                               \
    return new_pin(name, (void**)a);                                                          \
  }
HAL_STUB_PIN(float, hal_float_t)
HAL_STUB_PIN(bit, hal_bit_t)
HAL_STUB_PIN(s32, hal_s32_t)
HAL_STUB_PIN(u32, hal_u32_t)

void rtapi_print_msg(msg_level_t level, const char* fmt, ...) {
  va_list ap;
  if (level > RTAPI_MSG_ERR) return;
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
}
void rtapi_print(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
}
int rtapi_snprintf(char* buf, unsigned long int size, const char* fmt, ...) {
  va_list ap;
  int n;
  va_start(ap, fmt);
  n = vsnprintf(buf, size, fmt, ap);
  va_end(ap);
  return n;
}
