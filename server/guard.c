/*
** guard.c: the storage guard (see guard.h).
*/
#include "guard.h"

#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/statvfs.h>

#include "metrics.h"

void guard_init(guard *g, const char *db_path, uint64_t min_free)
{
    memset(g, 0, sizeof *g);
    snprintf(g->path, sizeof g->path, "%s", db_path);
    snprintf(g->dir, sizeof g->dir, "%s", db_path);
    char *slash = strrchr(g->dir, '/');
    if (!slash)
        snprintf(g->dir, sizeof g->dir, ".");
    else if (slash == g->dir)
        slash[1] = '\0';
    else
        *slash = '\0';
    g->min_free = min_free;
    atomic_init(&g->fault, STORE_FAULT_NONE);
    atomic_init(&g->full, 0);
    atomic_init(&g->io, 0);
}

void guard_note(guard *g, store_fault f)
{
    if (!g || f == STORE_FAULT_NONE) return;
    atomic_fetch_add(f == STORE_FAULT_FULL ? &g->full : &g->io, 1);
    atomic_store(&g->fault, (int)f);
}

/* Bytes free for the daemon on the database's file system; 0 on success. */
static int guard_free(const guard *g, uint64_t *free_bytes)
{
    struct statvfs v;
    if (statvfs(g->dir, &v)) return -1;
    *free_bytes = (uint64_t)v.f_bavail * (uint64_t)v.f_frsize;
    return 0;
}

void guard_opened(guard *g)
{
    struct stat st;
    if (stat(g->path, &st)) return;
    g->dev = st.st_dev;
    g->ino = st.st_ino;
    g->known = 1;
}

/* 0 when the database file is the one opened; else 503 with why. */
static int guard_file(const guard *g, char *why, size_t size)
{
    struct stat st;
    if (!g->known) return 0;
    if (stat(g->path, &st) == 0 && st.st_dev == g->dev && st.st_ino == g->ino) return 0;
    snprintf(why, size,
             "the database file was removed or replaced under the running daemon: nothing is "
             "stored until it is restarted");
    return 503;
}

int guard_admit(guard *g, char *why, size_t size)
{
    uint64_t avail;
    int st = guard_file(g, why, size);
    if (st) return st;
    if (!g->min_free || guard_free(g, &avail) || avail >= g->min_free) return 0;
    snprintf(why, size,
             "the disk holding the database has %.1f MiB free, below the floor of %.1f MiB "
             "(--min-free-disk): nothing new is stored until space is freed",
             (double)avail / 1048576.0, (double)g->min_free / 1048576.0);
    return 507;
}

int guard_ready(guard *g, store *s, char *why, size_t size)
{
    if (store_file_intact(s)) {
        snprintf(why, size, "%s", store_errmsg(s));
        return 0;
    }
    if (guard_admit(g, why, size)) return 0;
    int f = atomic_load(&g->fault);
    if (f == STORE_FAULT_NONE) return 1;
    if (store_probe_write(s) != STORE_OK) {
        snprintf(why, size, "the database cannot be written: %s", store_errmsg(s));
        return 0;
    }
    atomic_compare_exchange_strong(&g->fault, &f, STORE_FAULT_NONE); /* unless a new one */
    return 1;
}

int guard_write_metrics(const guard *g, FILE *out)
{
    int rc = metrics_write_sample(out, "pendulumd_storage_errors_total", "counter",
                                  "Database writes that failed on the disk, by kind.",
                                  "kind=\"full\"", (double)atomic_load(&g->full));
    rc |= metrics_write_sample(out, "pendulumd_storage_errors_total", "counter", NULL,
                               "kind=\"io\"", (double)atomic_load(&g->io));
    rc |= metrics_write_sample(out, "pendulumd_storage_writable", "gauge",
                               "1 while no disk fault is remembered.", "",
                               atomic_load(&g->fault) == STORE_FAULT_NONE ? 1.0 : 0.0);
    return rc ? -1 : 0;
}
