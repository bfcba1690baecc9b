/*
** test_spec_events.c: the "events" of a simulation spec (server/spec.c):
** each rule refused with the field it names, the defaults, terminal as
** false / true / N, and the spec as rendered (render_sim_spec) parsing
** back to the same events, which is how a stored simulation is read.
*/
#include <stdio.h>
#include <string.h>

#include "render.h"
#include "spec.h"
#include "unit.h"

#define EV_BASE "{\"y0\": [0.1, 0.2, 0, 0], \"t_span\": [0, 10], \"events\": "

/* Parse EV_BASE + events + "}"; the status, errors and spec into the out
** arguments (sim_spec_free *s afterwards). */
static spec_status ev_parse(const char *events, sim_spec *s, spec_errors *err)
{
    char body[2048];
    snprintf(body, sizeof body, EV_BASE "%s}", events);
    memset(err, 0, sizeof *err);
    sim_spec_default(s);
    json_t *root = spec_load(body, strlen(body), err);
    spec_status st = root ? spec_parse_simulation(root, NULL, s, NULL, err) : SPEC_MALFORMED;
    json_decref(root);
    return st;
}

/* 1 when events is refused (422) with an error on field whose message
** contains text. */
static int ev_refused(const char *events, const char *field, const char *text)
{
    sim_spec s;
    spec_errors err;
    spec_status st = ev_parse(events, &s, &err);
    sim_spec_free(&s);
    for (int i = 0; st == SPEC_INVALID && i < err.n; i++)
        if (!strcmp(err.e[i].field, field) && strstr(err.e[i].message, text)) return 1;
    for (int i = 0; i < err.n; i++)
        printf("      %s: field \"%s\": %s\n", events, err.e[i].field, err.e[i].message);
    return 0;
}

TEST(spec_events_defaults_and_terminal_forms)
{
    sim_spec s;
    spec_errors err;
    spec_status st = ev_parse("[{\"name\": \"theta_up\", \"variable\": \"theta\"},"
                              " {\"name\": \"e-low\", \"variable\": \"energy\", \"value\": -2.5,"
                              "  \"direction\": -1, \"terminal\": true},"
                              " {\"name\": \"x3\", \"variable\": \"x\", \"direction\": 1,"
                              "  \"terminal\": 3}, {\"name\": \"w\", \"variable\": \"omega\","
                              "  \"terminal\": false}]",
                              &s, &err);
    CHECK(st == SPEC_OK && s.n_events == 4);
    CHECK(!strcmp(s.events[0].name, "theta_up") && s.events[0].quantity == PENDULUM_THETA &&
          s.events[0].value == 0.0 && s.events[0].direction == 0 && s.events[0].terminal == 0);
    CHECK(s.events[1].quantity == SIM_EVENT_ENERGY && s.events[1].value == -2.5 &&
          s.events[1].direction == -1 && s.events[1].terminal == 1);
    CHECK(s.events[2].quantity == PENDULUM_X && s.events[2].terminal == 3);
    CHECK(s.events[3].quantity == PENDULUM_OMEGA && s.events[3].terminal == 0);
    /* the rendered spec parses back to the same events */
    json_t *js = render_sim_spec(&s);
    sim_spec back;
    spec_errors err2 = {0};
    sim_spec_default(&back);
    CHECK(spec_parse_simulation(js, NULL, &back, NULL, &err2) == SPEC_OK);
    CHECK(back.n_events == s.n_events);
    for (size_t i = 0; i < s.n_events && i < back.n_events; i++)
        CHECK_MSG(!memcmp(&back.events[i], &s.events[i], sizeof s.events[i]) ||
                      (!strcmp(back.events[i].name, s.events[i].name) &&
                       back.events[i].quantity == s.events[i].quantity &&
                       back.events[i].value == s.events[i].value &&
                       back.events[i].direction == s.events[i].direction &&
                       back.events[i].terminal == s.events[i].terminal),
                  "event %zu differs after the round trip", i);
    json_decref(js);
    sim_spec_free(&back);
    sim_spec_free(&s);
}

TEST(spec_events_refused_naming_the_field)
{
    CHECK(ev_refused("{}", "events", "must be an array"));
    CHECK(ev_refused("[3]", "events[0]", "must be an object"));
    CHECK(ev_refused("[{\"variable\": \"x\"}]", "events[0].name", "is required"));
    CHECK(ev_refused("[{\"name\": \"a\"}]", "events[0].variable", "is required"));
    CHECK(ev_refused("[{\"name\": \"a\", \"variable\": \"x\"}, {\"name\": \"b\", \"variable\": "
                     "\"x\"}, {\"name\": \"c\", \"variable\": \"speed\"}]",
                     "events[2].variable", "one of \"x\", \"theta\""));
    CHECK(ev_refused("[{\"name\": \"a.b\", \"variable\": \"x\"}]", "events[0].name", "A-Z a-z"));
    CHECK(ev_refused("[{\"name\": \"\", \"variable\": \"x\"}]", "events[0].name", "1 to 32"));
    CHECK(ev_refused("[{\"name\": \"a\", \"variable\": \"x\"}, {\"name\": \"a\", \"variable\": "
                     "\"v\"}]",
                     "events[1].name", "is the name of events[0]"));
    CHECK(ev_refused("[{\"name\": \"a\", \"variable\": \"x\", \"direction\": 2}]",
                     "events[0].direction", "between -1 and 1"));
    CHECK(ev_refused("[{\"name\": \"a\", \"variable\": \"x\", \"direction\": 0.5}]",
                     "events[0].direction", "whole number"));
    CHECK(ev_refused("[{\"name\": \"a\", \"variable\": \"x\", \"terminal\": 0}]",
                     "events[0].terminal", "between 1 and"));
    CHECK(ev_refused("[{\"name\": \"a\", \"variable\": \"x\", \"terminal\": \"yes\"}]",
                     "events[0].terminal", "false, true or"));
    CHECK(ev_refused("[{\"name\": \"a\", \"variable\": \"x\", \"value\": NaN}]", "events[0].value",
                     "finite"));
    CHECK(ev_refused("[{\"name\": \"a\", \"variable\": \"x\", \"when\": 1}]", "events[0].when",
                     "unknown field"));
    /* the count: SIM_MAX_EVENTS accepted, one more refused */
    char list[2048] = "[";
    for (int i = 0; i <= SIM_MAX_EVENTS; i++) {
        size_t used = strlen(list);
        snprintf(list + used, sizeof list - used, "%s{\"name\": \"e%d\", \"variable\": \"x\"}",
                 i ? ", " : "", i);
        if (i == SIM_MAX_EVENTS - 1) {
            sim_spec s;
            spec_errors err;
            char full[sizeof list + 2];
            size_t n = strlen(list); /* < sizeof list: room for "]" and the NUL */
            memcpy(full, list, n);
            memcpy(full + n, "]", 2);
            CHECK(ev_parse(full, &s, &err) == SPEC_OK && s.n_events == SIM_MAX_EVENTS);
            sim_spec_free(&s);
        }
    }
    strcat(list, "]");
    CHECK(ev_refused(list, "events", "at most 16 events"));
}

/* server/openapi.json states the parser's bounds: the count, the name's
** length, the variables. */
TEST(spec_events_openapi_states_the_bounds)
{
    json_error_t jerr;
    json_t *doc = json_load_file("server/openapi.json", 0, &jerr);
    const json_t *schemas = json_object_get(json_object_get(doc, "components"), "schemas");
    const json_t *events = json_object_get(
        json_object_get(json_object_get(schemas, "SimulationSpec"), "properties"), "events");
    const json_t *ev = json_object_get(json_object_get(schemas, "EventSpec"), "properties");
    const json_t *vars = json_object_get(json_object_get(ev, "variable"), "enum");
    static const char *const want[] = {"x", "theta", "v", "omega", "energy"};
    int same = json_array_size(vars) == 5;
    for (size_t i = 0; same && i < 5; i++)
        same = !strcmp(json_string_value(json_array_get(vars, i))
                           ? json_string_value(json_array_get(vars, i))
                           : "",
                       want[i]);
    CHECK(json_integer_value(json_object_get(events, "maxItems")) == SIM_MAX_EVENTS);
    CHECK(json_integer_value(json_object_get(json_object_get(ev, "name"), "maxLength")) ==
          SIM_EVENT_NAME_MAX);
    CHECK_MSG(same, "EventSpec.variable: enum differs from the parser's variables");
    json_decref(doc);
}
