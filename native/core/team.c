/* The thread team: helpers that stay alive for the simulation's whole life.
 *
 * A phase is a set of independent tasks (the boundary groups, the vessel groups).  The
 * leader (the thread that called hemo_advance) publishes it by raising the sequence
 * number; every member then *claims* tasks (one atomic increment of the claim counter),
 * runs them and counts them done; the leader returns when all are done.  Why it cannot
 * hang: the leader claims tasks too, so it waits only for tasks a running helper has
 * claimed, and a helper waits for nothing while it holds a task.  A helper that is late
 * (descheduled) finds every task claimed and waits for the next phase.
 *
 * Waiting: a member spins briefly (x86 `pause`), then a helper blocks on a condition
 * variable and the leader yields its core.  Blocking matters when the machine is busy:
 * a helper that spins while another process wants the core takes it from the leader's
 * work (issue: two threads beside a CPU-bound process must not be slower than one). */
#include "team.h"

#include <stdatomic.h>
#include <stdlib.h>

#ifdef _WIN32
#include <windows.h>
typedef HANDLE thread_t;
typedef SRWLOCK mutex_t;
typedef CONDITION_VARIABLE cond_t;
#define mutex_init(m) InitializeSRWLock(m)
#define mutex_lock(m) AcquireSRWLockExclusive(m)
#define mutex_unlock(m) ReleaseSRWLockExclusive(m)
#define mutex_destroy(m) ((void)0)
#define cond_init(c) InitializeConditionVariable(c)
#define cond_wait(c, m) SleepConditionVariableSRW(c, m, INFINITE, 0)
#define cond_broadcast(c) WakeAllConditionVariable(c)
#define cond_destroy(c) ((void)0)
#define yield_core() SwitchToThread()
#else
#include <pthread.h>
#include <sched.h>
typedef pthread_t thread_t;
typedef pthread_mutex_t mutex_t;
typedef pthread_cond_t cond_t;
#define mutex_init(m) pthread_mutex_init(m, NULL)
#define mutex_lock(m) pthread_mutex_lock(m)
#define mutex_unlock(m) pthread_mutex_unlock(m)
#define mutex_destroy(m) pthread_mutex_destroy(m)
#define cond_init(c) pthread_cond_init(c, NULL)
#define cond_wait(c, m) pthread_cond_wait(c, m)
#define cond_broadcast(c) pthread_cond_broadcast(c)
#define cond_destroy(c) pthread_cond_destroy(c)
#define yield_core() sched_yield()
#endif

#if defined(__x86_64__) || defined(__i386__) || defined(_M_X64)
#include <immintrin.h>
#define cpu_pause() _mm_pause()
#elif defined(__aarch64__)
#define cpu_pause() __asm__ __volatile__("yield")
#else
#define cpu_pause() ((void)0)
#endif

/* Spins before a helper blocks (a pause is 10-140 cycles: tens of microseconds in all,
 * longer than the serial work between two phases of a step, far shorter than a step of
 * another process's time slice) and before the leader starts to yield. */
#define HELPER_SPINS 4000
#define LEADER_SPINS 4000

/* the claim word: the phase's sequence number above CLAIM_BITS, the next task below */
#define CLAIM_BITS 24
#define TASK_MASK ((INT64_C(1) << CLAIM_BITS) - 1)

struct team {
    /* each hot word on a cache line of its own */
    _Alignas(64) _Atomic int64_t seq;   /* the published phase (0: none yet) */
    _Alignas(64) _Atomic int64_t claim;
    _Alignas(64) _Atomic int64_t done;
    _Alignas(64) _Atomic int64_t sleepers;
    _Alignas(64) _Atomic int stop;
    _Atomic int kind;
    _Atomic int64_t n_tasks;
    _Atomic int resting;  /* between calls: helpers block at once */
    mutex_t lock;
    cond_t wake;
    team_task run_task;
    void *ctx;
    int n_helpers;
    thread_t *threads;
};

/* Claim and run tasks of phase seq until none is left. */
static void take_tasks(team *t, int64_t seq, int kind, int64_t n_tasks) {
    for (;;) {
        int64_t word = atomic_load_explicit(&t->claim, memory_order_acquire);
        int64_t task = word & TASK_MASK;
        if ((word >> CLAIM_BITS) != seq || task >= n_tasks) return;
        if (!atomic_compare_exchange_weak_explicit(&t->claim, &word, word + 1,
                                                   memory_order_acq_rel, memory_order_relaxed))
            continue;
        t->run_task(t->ctx, kind, task);
        atomic_fetch_add_explicit(&t->done, 1, memory_order_release);
    }
}

/* A helper waits for a phase after last_seq: its number, or 0 when the team stops. */
static int64_t next_phase(team *t, int64_t last_seq) {
    for (int spins = 0;; spins++) {
        int64_t seq = atomic_load_explicit(&t->seq, memory_order_acquire);
        if (seq != last_seq) return seq;
        if (atomic_load_explicit(&t->stop, memory_order_acquire)) return 0;
        if (!atomic_load_explicit(&t->resting, memory_order_relaxed)) {
            if (spins < HELPER_SPINS) cpu_pause();
            else yield_core();
            continue;
        }
        mutex_lock(&t->lock);
        atomic_fetch_add(&t->sleepers, 1);
        while (atomic_load(&t->seq) == last_seq && !atomic_load(&t->stop))
            cond_wait(&t->wake, &t->lock);
        atomic_fetch_sub(&t->sleepers, 1);
        mutex_unlock(&t->lock);
        spins = 0;
    }
}

#ifdef _WIN32
static DWORD WINAPI helper_main(LPVOID arg)
#else
static void *helper_main(void *arg)
#endif
{
    team *t = arg;
    int64_t seq = 0;
    while ((seq = next_phase(t, seq)) != 0) {
        int kind = atomic_load_explicit(&t->kind, memory_order_acquire);
        int64_t n = atomic_load_explicit(&t->n_tasks, memory_order_acquire);
        take_tasks(t, seq, kind, n);
    }
    return 0;
}

team *team_start(int n_members, team_task task, void *ctx) {
    if (n_members < 2) return NULL;
    team *t = calloc(1, sizeof *t);
    if (!t) return NULL;
    t->threads = calloc((size_t)(n_members - 1), sizeof *t->threads);
    if (!t->threads) {
        free(t);
        return NULL;
    }
    mutex_init(&t->lock);
    cond_init(&t->wake);
    t->run_task = task;
    t->ctx = ctx;
    atomic_store(&t->resting, 1);
    for (int k = 0; k < n_members - 1; k++) {
#ifdef _WIN32
        t->threads[k] = CreateThread(NULL, 0, helper_main, t, 0, NULL);
        int failed = t->threads[k] == NULL;
#else
        int failed = pthread_create(&t->threads[k], NULL, helper_main, t) != 0;
#endif
        if (failed) break;
        t->n_helpers = k + 1;
    }
    if (t->n_helpers == 0) {
        team_stop(t);
        return NULL;
    }
    return t;
}

void team_run_phase(team *t, int kind, int64_t n_tasks) {
    int64_t seq = atomic_load_explicit(&t->seq, memory_order_relaxed) + 1;
    atomic_store_explicit(&t->resting, 0, memory_order_relaxed);
    atomic_store_explicit(&t->kind, kind, memory_order_relaxed);
    atomic_store_explicit(&t->n_tasks, n_tasks, memory_order_relaxed);
    atomic_store_explicit(&t->done, 0, memory_order_relaxed);
    atomic_store_explicit(&t->claim, seq << CLAIM_BITS, memory_order_relaxed);
    atomic_store(&t->seq, seq);  /* last (sequentially consistent): it publishes the rest */
    if (atomic_load(&t->sleepers) > 0) {
        mutex_lock(&t->lock);
        cond_broadcast(&t->wake);
        mutex_unlock(&t->lock);
    }
    take_tasks(t, seq, kind, n_tasks);
    for (int spins = 0; atomic_load_explicit(&t->done, memory_order_acquire) < n_tasks; spins++) {
        if (spins < LEADER_SPINS) cpu_pause();
        else yield_core();
    }
}

void team_rest(team *t) { atomic_store_explicit(&t->resting, 1, memory_order_relaxed); }

void team_stop(team *t) {
    if (!t) return;
    mutex_lock(&t->lock);
    atomic_store(&t->stop, 1);
    cond_broadcast(&t->wake);
    mutex_unlock(&t->lock);
    for (int k = 0; k < t->n_helpers; k++) {
#ifdef _WIN32
        WaitForSingleObject(t->threads[k], INFINITE);
        CloseHandle(t->threads[k]);
#else
        pthread_join(t->threads[k], NULL);
#endif
    }
    cond_destroy(&t->wake);
    mutex_destroy(&t->lock);
    free(t->threads);
    free(t);
}
