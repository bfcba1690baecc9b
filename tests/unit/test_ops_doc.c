/*
** test_ops_doc.c: docs/OPERATIONS.md against serve.c's table of settings
** (serve_flag_table): the flags table lists every flag with its variable
** and default and no other; the Limits table has a row for every limit,
** with the same default and what happens past it. Tests run from the
** repository root, as test_limits.c reads server/openapi.json.
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "serve.h"
#include "unit.h"

#define DOC_ROWS 64

/* One table row that documents a flag: its cells, backticks removed. */
typedef struct doc_row {
    char flag[48], var[64], dflt[96], text[32];
} doc_row;

/* Cell k (0: the flag's) of the row at line into out[size], trimmed and
** without backticks; "" when the row has fewer cells. */
static void doc_cell(const char *line, int k, char *out, size_t size)
{
    const char *p = line;
    size_t o = 0;
    for (int bar = -1; *p && *p != '\n' && bar < k; p++)
        if (*p == '|') bar++;
    while (*p == ' ') p++;
    for (; *p && *p != '\n' && *p != '|' && o + 1 < size; p++)
        if (*p != '`') out[o++] = *p;
    while (o && out[o - 1] == ' ') o--;
    out[o] = '\0';
}

/* The rows "| `--NAME ...` | ..." of the section that starts with heading
** (up to the next "## "), into rows[DOC_ROWS]; their count. */
static int doc_rows(const char *doc, const char *heading, doc_row *rows)
{
    const char *at = strstr(doc, heading), *end = at ? strstr(at + 1, "\n## ") : NULL;
    int n = 0;
    for (const char *l = at; l && (!end || l < end) && n < DOC_ROWS; l = strchr(l, '\n')) {
        l += *l == '\n';
        if (strncmp(l, "| `--", 5) != 0) continue;
        doc_row *r = &rows[n++];
        memset(r, 0, sizeof *r);
        doc_cell(l, 0, r->flag, sizeof r->flag);
        memmove(r->flag, r->flag + 2, strlen(r->flag + 2) + 1);
        r->flag[strcspn(r->flag, " ")] = '\0';
        doc_cell(l, 1, r->var, sizeof r->var);
        doc_cell(l, 2, r->dflt, sizeof r->dflt);
        doc_cell(l, 3, r->text, sizeof r->text);
    }
    return n;
}

static const doc_row *doc_find(const doc_row *rows, int n, const char *flag)
{
    for (int i = 0; i < n; i++)
        if (!strcmp(rows[i].flag, flag)) return &rows[i];
    return NULL;
}

/* The rows of section heading of docs/OPERATIONS.md into rows[DOC_ROWS]:
** their count, -1 when the file cannot be read. */
static int doc_table(const char *heading, doc_row *rows)
{
    FILE *f = fopen("docs/OPERATIONS.md", "rb");
    char *buf = f ? calloc(1, 1 << 20) : NULL;
    if (buf && fread(buf, 1, (1 << 20) - 1, f) == 0) buf[0] = '\0';
    if (f) fclose(f);
    int n = buf ? doc_rows(buf, heading, rows) : -1;
    free(buf);
    return n;
}

TEST(ops_doc_flags_table_is_serve_table)
{
    size_t n;
    const serve_flag *t = serve_flag_table(&n);
    doc_row rows[DOC_ROWS];
    int nr = doc_table("## Flags and environment", rows);
    CHECK_MSG(nr == (int)n, "docs/OPERATIONS.md lists %d flags, serve.c has %zu", nr, n);
    for (size_t i = 0; i < n; i++) {
        char var[64];
        const doc_row *r = doc_find(rows, nr, t[i].name);
        serve_flag_variable(t[i].name, var, sizeof var);
        CHECK_MSG(r != NULL, "--%s is not in the flags table", t[i].name);
        CHECK_MSG(!strcmp(r->var, var), "--%s: variable %s, the table says %s", t[i].name, r->var,
                  var);
        CHECK_MSG(!strcmp(r->dflt, t[i].dflt ? t[i].dflt : "none"),
                  "--%s: default '%s' in the doc, '%s' in serve.c", t[i].name, r->dflt,
                  t[i].dflt ? t[i].dflt : "none");
    }
}

TEST(ops_doc_limits_table_has_every_limit)
{
    size_t n;
    const serve_flag *t = serve_flag_table(&n);
    doc_row rows[DOC_ROWS];
    int nr = doc_table("## Limits", rows), limits = 0;
    CHECK(nr > 0);
    for (size_t i = 0; i < n; i++) {
        if (!t[i].limit) continue;
        limits++;
        char var[64];
        const doc_row *r = doc_find(rows, nr, t[i].name);
        serve_flag_variable(t[i].name, var, sizeof var);
        CHECK_MSG(r != NULL, "the limit --%s has no row in the Limits table", t[i].name);
        CHECK_MSG(!strcmp(r->var, var), "--%s: variable '%s' in Limits", t[i].name, r->var);
        const char *want = t[i].dflt ? t[i].dflt : "none";
        CHECK_MSG(!strncmp(r->dflt, want, strlen(want)),
                  "--%s: default '%s' in Limits, '%s' in serve.c", t[i].name, r->dflt, want);
        CHECK_MSG(strlen(r->text) >= 8, "--%s: the Limits row does not say what happens past it",
                  t[i].name);
    }
    for (int i = 0; i < nr; i++) {
        size_t k = 0;
        while (k < n && strcmp(t[k].name, rows[i].flag)) k++;
        CHECK_MSG(k < n && t[k].limit, "the Limits table names --%s, not a limit of serve.c",
                  rows[i].flag);
    }
    CHECK(limits >= 10);
}
