/* The core as one translation unit: each concern has its file, and compiling them
 * together lets the compiler inline the small per-cell and per-end functions across files
 * (the tube law inside the flux loops, the port laws inside the boundary tasks) without
 * link-time optimisation, which not every toolchain the FMUs are built with has. */
#include "waveforms.c"
#include "ports.c"
#include "junctions.c"
#include "stenosis.c"
#include "boundaries.c"
#include "fluxes.c"
#include "hancock.c"
#include "ab2.c"
#include "viscous.c"
#include "phases.c"
#include "time_loop.c"
#include "team.c"
#include "api.c"
#include "formulas.c"
#include "lumped.c"
#include "windkessel.c"
#include "heart.c"
#include "venous_return.c"
#include "layout_rows.c"
