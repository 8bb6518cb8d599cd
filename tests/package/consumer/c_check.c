/* The installed C API from C11: the header compiles as C, the library links, a call answers. */
#include <clearroute/clearroute.h>

#include <stdio.h>
#include <string.h>

int main(void) {
  cr_tileset* tileset = NULL;
  const cr_status s = cr_tileset_open("/nonexistent/tiles", NULL, &tileset);
  if (s != CR_ERROR_TILESET || tileset != NULL || strstr(cr_last_error(), "/nonexistent/tiles") == NULL) {
    fprintf(stderr, "c_check: cr_tileset_open gave %d (%s)\n", (int)s, cr_last_error());
    return 1;
  }
  if (strcmp(cr_version(), CLEARROUTE_VERSION_STRING) != 0) return 1;
  printf("c_check: clearroute %s from C: %s\n", cr_version(), cr_last_error());
  return 0;
}
