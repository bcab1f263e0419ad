/* Creates a machine through the C API from a mechanism and/or a calibration file and says
 * what pdcal_create answered: exit 0 when it made one, 2 with the message on stderr when it
 * returned NULL. The errors catalog test (tests/python/test_errors_catalog.py) runs it.
 *
 *   pdcal_c_create MECHANISM.json|- CALIBRATION.json|-
 */
#include <stdio.h>
#include <string.h>

#include "pdcal_c.h"

int main(int argc, char** argv) {
  char msg[1024] = "";
  if (argc != 3) {
    fprintf(stderr, "usage: pdcal_c_create MECHANISM.json|- CALIBRATION.json|-\n");
    return 1;
  }
  const char* mech = strcmp(argv[1], "-") == 0 ? NULL : argv[1];
  const char* cal = strcmp(argv[2], "-") == 0 ? NULL : argv[2];
  pdcal_machine* m = pdcal_create(mech, cal, msg, sizeof msg);
  if (!m) {
    fprintf(stderr, "pdcal_c_create: error: %s\n", msg);
    return 2;
  }
  pdcal_destroy(m);
  return 0;
}
