/* A team of threads for one simulation: the caller leads, helpers take the tasks of each
 * phase the leader publishes (team.c says how it waits). */
#ifndef HEMO_TEAM_H
#define HEMO_TEAM_H

#include <stdint.h>

typedef struct team team;
/* task(ctx, kind, g): task g of a phase of `kind` */
typedef void (*team_task)(void *ctx, int kind, int64_t g);

/* A team of n_members (the caller and n_members - 1 helper threads), or NULL when the
 * threads cannot be started (the caller then runs every task itself). */
team *team_start(int n_members, team_task task, void *ctx);
/* Run tasks 0 .. n_tasks-1 of `kind` on the team (the caller takes its share) and return
 * when every one is done. */
void team_run_phase(team *t, int kind, int64_t n_tasks);
/* After a call: the helpers stop spinning and sleep until the next phase. */
void team_rest(team *t);
void team_stop(team *t);

#endif
