/* The native FMU binary, one translation unit: the solver core, the FMU layer, the units.
 * Only the fmi2* (and fmi3*) functions are exported; the core's own API stays inside. */
#define HEMO_API
#include "../core/hemo_core.c"
#include "../fmi2_python/resource_uri.c"
#include "unit_file.c"
#include "instance.c"
#include "tree.c"
#include "lumped_units.c"
#include "fmi2.c"
#include "fmi3.c"
