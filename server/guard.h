/*
** guard.h: the storage guard: what the daemon knows about the disk under
** its database, so that a full or failing disk is answered clearly instead
** of with "internal database error".
**
**   - a free-space floor (--min-free-disk): below it, requests that would
**     store something new (simulations, datasets, jobs) are refused with
**     507 before SQLite runs out of room;
**   - the disk faults that store calls met (SQLITE_FULL, I/O errors, the
**     file removed or replaced), counted for /metrics and remembered: while
**     one is remembered the daemon is not ready, and readiness probes with a
**     write that changes nothing until writes work again;
**   - readiness itself: the database file still in place, the floor, the
**     probe.
**
** One guard lives in serve_app for the daemon's life; request threads and
** workers call it concurrently (atomics only, no lock).
*/
#ifndef GUARD_H
#define GUARD_H

#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <sys/types.h>

#include "store.h"

typedef struct guard {
    char path[1024]; /* the database file */
    char dir[1024];  /* the folder holding it */
    int known;       /* dev and ino are the file's once opened (guard_opened) */
    dev_t dev;
    ino_t ino;
    uint64_t min_free; /* --min-free-disk, bytes; 0: no floor */
    atomic_int fault;  /* STORE_FAULT_* of the last disk fault not yet cleared */
    atomic_llong full; /* faults counted since start, by kind */
    atomic_llong io;
} guard;

/* Set up g for the database at db_path (borrowed for the call). */
void guard_init(guard *g, const char *db_path, uint64_t min_free);

/* The database file is open now: remember which file it is, to notice it
** removed or replaced later. */
void guard_opened(guard *g);

/* Record a disk fault (STORE_FAULT_NONE, or g NULL: nothing to record). */
void guard_note(guard *g, store_fault f);

/* 0 when new data may be stored; else 507 with why[size] filled (the free
** space and the floor), or 503 when the database file was removed or
** replaced since guard_opened. */
int guard_admit(guard *g, char *why, size_t size);

/* 1 when the database can be written: the file in place, the free space
** above the floor, no disk fault remembered (or a probe write on s now
** succeeds, which forgets it). Else 0 with why[size] filled. */
int guard_ready(guard *g, store *s, char *why, size_t size);

/* The counters, Prometheus text. 0, or -1 when out failed. */
int guard_write_metrics(const guard *g, FILE *out);

#endif
