/*
** api_presets.h: GET /v1/presets, the training presets as the daemon
** expands them, for clients that offer a preset and its settings (the
** dashboard's training form) without a copy of their own.
**
** Every value comes from core's presets (pinn_config_preset) and every
** bound and description from its field table (pinn_config_fields), the
** same that spec_parse_training applies: what the list says is what a
** POST /v1/models with that preset and no overrides trains.
*/
#ifndef API_PRESETS_H
#define API_PRESETS_H

#include <jansson.h>

#include "http.h"

/* 200 {"default": "accurate", "items": [{"name", "default", "network":
** {...}, "training": {...}}, ...], "fields": [{"section", "name", "type",
** "minimum", "maximum", "exclusive_minimum", "exclusive_maximum", "rule",
** "description"}, ...]}: items in pinn_preset_names order, fields in the
** table's order (a bound that does not exist is null). Read-only: no
** database, no request body. */
void api_presets_list(http_request *req, http_response *res);

/* The document of api_presets_list, a new reference (NULL when out of
** memory). */
json_t *api_presets_doc(void);

#endif
