/*
** embed.c: lookup in the generated table of embedded files (embed.h).
*/
#include "embed.h"

#include <string.h>

const embed_file *embed_find(const char *name)
{
    for (size_t i = 0; i < embed_count; i++)
        if (strcmp(embed_files[i].name, name) == 0) return &embed_files[i];
    return NULL;
}
