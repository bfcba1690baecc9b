/*
** embed.h: files compiled into the binary (migrations, the OpenAPI
** document, the dashboard), so that `pendulumd serve` runs from anywhere
** without a data directory. The table is generated at build time by
** tools/embed.sh from the files listed in the Makefile's EMBED_FILES.
*/
#ifndef EMBED_H
#define EMBED_H

#include <stddef.h>

typedef struct embed_file {
    const char *name;          /* repository path, e.g. "migrations/0001_init.sql" */
    const unsigned char *data; /* NUL-terminated (the NUL is not counted in len) */
    size_t len;
} embed_file;

/* The table, sorted as the Makefile lists the files; ends with a NULL name. */
extern const embed_file embed_files[];
extern const size_t embed_count;

/* The file with this exact name, or NULL. Static storage: never freed. */
const embed_file *embed_find(const char *name);

#endif
