/*
** pendulumctl.c: the command-line client of the pendulumd daemon.
**
**   pendulumctl [--server URL] [--token TOKEN] [--json] COMMAND [ARGS]
**
** main finds the subcommand, parses its flags (ctl_args), sets up the HTTP
** layer (ctl_http) from flags over environment over defaults, and runs it.
** The subcommands live in ctl_sim.c (simulate, cases), ctl_model.c
** (train, predict, compare, cancel, export, import), ctl_exp.c
** (model versions and aliases, tag, compare of several), ctl_data.c
** (dataset, fit), ctl_sweep.c (sweep), ctl_jobs.c (jobs, status, wait:
** every kind of id) and ctl_cmd.c (list, delete). See docs/CLIENT.md.
*/
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "ctl_cmd.h"
#include "ctl_data.h"
#include "ctl_exp.h"
#include "ctl_jobs.h"
#include "ctl_model.h"
#include "ctl_sim.h"
#include "ctl_sweep.h"

#define CTL_DEFAULT_URL "http://127.0.0.1:8080"

static const ctl_command *const ctl_commands[] = {
    &ctl_sim_simulate,  &ctl_model_train,   &ctl_jobs_status, &ctl_jobs_wait,    &ctl_jobs_jobs,
    &ctl_model_predict, &ctl_model_compare, &ctl_cmd_list,    &ctl_model_cancel, &ctl_cmd_delete,
    &ctl_model_export,  &ctl_model_import,  &ctl_exp_model,   &ctl_exp_tag,      &ctl_data_dataset,
    &ctl_data_fit,      &ctl_sweep_sweep,   &ctl_sim_cases,   &ctl_cmd_health,
};
#define CTL_NCOMMANDS ((int)(sizeof ctl_commands / sizeof ctl_commands[0]))

static void ctl_usage(FILE *out)
{
    fputs("usage: pendulumctl [--server URL] [--token TOKEN] [--json] COMMAND [ARGS]\n"
          "commands:\n",
          out);
    for (int i = 0; i < CTL_NCOMMANDS; i++)
        fprintf(out, "  %-10s %s\n", ctl_commands[i]->name, ctl_commands[i]->summary);
    fputs("global options (before or after the command):\n", out);
    ctl_args_usage(out, ctl_cmd_global_flags);
    fputs("Run 'pendulumctl COMMAND --help' for a command's options.\n"
          "Exit status: 0 ok, 1 server error or failed/cancelled job, 2 usage or local file\n"
          "error, 3 the server could not be reached.\n",
          out);
}

static void ctl_command_usage(FILE *out, const ctl_command *cmd)
{
    fprintf(out, "usage: pendulumctl %s%s%s\n  %s\n", cmd->name, *cmd->synopsis ? " " : "",
            cmd->synopsis, cmd->summary);
    if (cmd->flags[0].name || (cmd->extra && cmd->extra[0].name)) fputs("options:\n", out);
    ctl_args_usage(out, cmd->flags);
    if (cmd->extra) ctl_args_usage(out, cmd->extra);
    fputs("global options:\n", out);
    ctl_args_usage(out, ctl_cmd_global_flags);
}

/* Index of the subcommand word: the first argument that is neither an
** option nor the value of a global option given as "--server URL". */
static int ctl_find_command(int argc, char **argv)
{
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--server") || !strcmp(argv[i], "--token"))
            i++;
        else if (argv[i][0] != '-')
            return i;
    }
    return -1;
}

static const ctl_command *ctl_lookup(const char *name)
{
    for (int i = 0; i < CTL_NCOMMANDS; i++)
        if (!strcmp(ctl_commands[i]->name, name)) return ctl_commands[i];
    return NULL;
}

/* Flag, else environment variable, else the default. */
static const char *ctl_setting(const ctl_args *a, const char *flag, const char *env,
                               const char *dflt)
{
    const char *v = ctl_args_get(a, flag);
    if (!v) v = getenv(env);
    return v && *v ? v : dflt;
}

static int ctl_run(const ctl_command *cmd, int argc, char **argv)
{
    const ctl_flag *const tables[] = {ctl_cmd_global_flags, cmd->flags, cmd->extra, NULL};
    char err[256];
    ctl_args a;
    ctl c;
    memset(&c, 0, sizeof c);
    c.cmd = cmd->name;
    if (ctl_args_parse(&a, argc, argv, tables, err, sizeof err))
        return ctl_cmd_usage_error(&c, "%s", err);
    if (ctl_args_get(&a, "help")) {
        ctl_command_usage(stdout, cmd);
        return CTL_OK;
    }
    c.json = ctl_args_get(&a, "json") != NULL;
    c.csv = ctl_args_get(&a, "csv") != NULL;
    c.tty = isatty(STDOUT_FILENO);
    if (c.json && c.csv) return ctl_cmd_usage_error(&c, "--json or --csv, not both");
    const char *url = ctl_setting(&a, "server", "PENDULUMD_URL", CTL_DEFAULT_URL);
    const char *token = ctl_setting(&a, "token", "PENDULUMD_TOKEN", NULL);
    if (ctl_http_init(&c.http, url, token)) {
        fprintf(stderr, "pendulumctl: out of memory\n");
        return CTL_EFAIL;
    }
    int rc = cmd->run(&c, &a);
    ctl_http_free(&c.http);
    return rc;
}

int main(int argc, char **argv)
{
    int at = ctl_find_command(argc, argv);
    if (at < 0) {
        int help = argc == 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"));
        ctl_usage(help ? stdout : stderr);
        return help ? CTL_OK : CTL_EUSAGE;
    }
    const ctl_command *cmd = ctl_lookup(argv[at]);
    if (!cmd) {
        if (!strcmp(argv[at], "help")) {
            ctl_usage(stdout);
            return CTL_OK;
        }
        fprintf(stderr, "pendulumctl: unknown command '%s'\n", argv[at]);
        ctl_usage(stderr);
        return CTL_EUSAGE;
    }
    /* the command's arguments: everything but argv[0] and the command word */
    char **args = malloc((size_t)argc * sizeof *args);
    if (!args) return CTL_EFAIL;
    int n = 0;
    for (int i = 1; i < argc; i++)
        if (i != at) args[n++] = argv[i];
    if (curl_global_init(CURL_GLOBAL_DEFAULT)) {
        free(args);
        fprintf(stderr, "pendulumctl: cannot initialise libcurl\n");
        return CTL_EFAIL;
    }
    int rc = ctl_run(cmd, n, args);
    curl_global_cleanup();
    free(args);
    return rc;
}
